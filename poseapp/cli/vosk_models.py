"""`poseapp models`: list the Vosk speech models found, download the small ones."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``models list`` and ``models download`` (cheap: no heavy imports here)."""
    parser = sub.add_parser(
        "models",
        help="find or download Vosk speech models",
        description="Vosk speech models: where poseapp looks, and downloading the small ones.",
    )
    parser.set_defaults(func=lambda args: parser.print_help() or 0)
    commands = parser.add_subparsers(dest="models_command", metavar="SUBCOMMAND")

    listing = commands.add_parser("list", help="show the models found and where poseapp looked")
    listing.set_defaults(func=list_models)

    fetch = commands.add_parser(
        "download",
        help="download a small grammar-capable model (the only network access poseapp makes)",
        description="Download, verify and install vosk-model-small-es-0.42 (es) or "
        "vosk-model-small-en-us-0.15 (en) from alphacephei.com.",
    )
    fetch.add_argument("language", choices=("es", "en"), help="model language")
    fetch.add_argument("--dir", help="install into this folder (default: models/ or user dir)")
    fetch.add_argument(
        "--zip", metavar="FILE", help="install from a zip downloaded elsewhere (no network)"
    )
    fetch.add_argument("--url", help="download the zip from this address instead (a mirror)")
    fetch.add_argument(
        "--timeout", type=float, default=15.0, help="network timeout in seconds (default 15)"
    )
    fetch.set_defaults(func=download_model)


def list_models(args: argparse.Namespace) -> int:
    """Print every model found, then every place searched."""
    import os

    from poseapp.speech import vosk_models as models

    found = models.find_models()
    if found:
        print("Vosk models found:")
        for model in found:
            kind = "grammar ok" if model.grammar_capable else "static graph: no grammar"
            print(f"  {model.path}  [{model.source}, {kind}]")
    else:
        print("No Vosk model found. Get one with: poseapp models download es")
    print("Searched:")
    env = os.environ.get(models.ENV_VAR)
    print(f"  ${models.ENV_VAR}: {env if env else '(not set)'}")
    for source, folder in models.search_dirs():
        state = "" if folder.is_dir() else "  (missing)"
        print(f"  {folder}  [{source}]{state}")
    return 0


def download_model(args: argparse.Namespace) -> int:
    """Download (or install from --zip) and print the installed directory."""
    from poseapp.cli import CliError
    from poseapp.speech import vosk_models as models

    try:
        path = models.download(
            args.language, args.dir, timeout=args.timeout, url=args.url, zip_file=args.zip
        )
    except models.ModelDownloadError as exc:
        raise CliError(str(exc)) from None
    print(f"model ready: {path}")
    return 0
