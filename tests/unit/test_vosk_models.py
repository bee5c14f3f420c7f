"""Model resolution order, the models/ search, and download/verify/atomic install."""

from __future__ import annotations

import http.server
import os
import threading
import time
import zipfile
from pathlib import Path

import pytest

from poseapp.cli import main
from poseapp.speech import vosk_models as models
from poseapp.speech.vosk_models import (
    DEFAULT_MODELS,
    ModelDownloadError,
    ModelNotFound,
    download,
    find_models,
    resolve_model,
    search_dirs,
)

ES = DEFAULT_MODELS["es"]
MODEL_FILES = {
    "am/final.mdl": b"m" * 1000,
    "conf/model.conf": b"--beam=10\n",
    "graph/HCLr.fst": b"h" * 1000,
    "graph/Gr.fst": b"g" * 1000,
}


def make_model(folder: Path, name: str, files: dict[str, bytes] = MODEL_FILES) -> Path:
    root = folder / name
    for relative, content in files.items():
        (root / relative).parent.mkdir(parents=True, exist_ok=True)
        (root / relative).write_bytes(content)
    return root


def make_zip(path: Path, name: str = ES, files: dict[str, bytes] = MODEL_FILES) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for relative, content in files.items():
            archive.writestr(f"{name}/{relative}", content)
        archive.writestr(f"{name}/README", os.urandom(1_200_000))  # above the size floor
    return path


@pytest.fixture(autouse=True)
def clean_env(monkeypatch, tmp_path):
    monkeypatch.delenv(models.ENV_VAR, raising=False)
    monkeypatch.delenv("VOSK_MODEL_PATH", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))


def test_explicit_path_comes_first(tmp_path, monkeypatch):
    explicit = make_model(tmp_path, "mine")
    monkeypatch.setenv(models.ENV_VAR, str(make_model(tmp_path, "from-env")))
    assert resolve_model(explicit, "es", dirs=[]) == explicit
    with pytest.raises(ModelNotFound, match=r"--asr-model .*nowhere is not a Vosk model"):
        resolve_model(tmp_path / "nowhere", "es", dirs=[])


def test_environment_variable_before_the_folders(tmp_path, monkeypatch):
    folder = tmp_path / "models"
    make_model(folder, ES)
    from_env = make_model(tmp_path, "from-env")
    monkeypatch.setenv(models.ENV_VAR, str(from_env))
    assert resolve_model(None, "es", dirs=[("project", folder)]) == from_env
    broken = tmp_path / "broken"
    broken.mkdir()
    monkeypatch.setenv(models.ENV_VAR, str(broken))
    with pytest.raises(ModelNotFound, match=r"POSEAPP_VOSK_MODEL.*no am/final.mdl"):
        resolve_model(None, "es", dirs=[("project", folder)])


def test_folders_in_order_matching_the_language(tmp_path):
    first, second = tmp_path / "first", tmp_path / "second"
    make_model(first, "vosk-model-small-en-us-0.15")
    make_model(first, "vosk-model-es-0.42")  # the big one: not preferred
    make_model(first, "vosk-model-small-es-0.3")
    make_model(second, ES)
    incomplete = first / "vosk-model-small-es-9.9"
    (incomplete / "am").mkdir(parents=True)  # half-extracted: skipped
    dirs = [("project", first), ("vosk", second)]
    assert resolve_model(None, "es", dirs=dirs) == first / "vosk-model-small-es-0.3"
    assert resolve_model(None, "en", dirs=dirs) == first / "vosk-model-small-en-us-0.15"
    make_model(first, ES)
    assert resolve_model(None, "es", dirs=dirs) == first / ES  # poseapp's default name wins


def test_not_found_says_how_to_get_one(tmp_path):
    with pytest.raises(ModelNotFound) as error:
        resolve_model(None, "es", dirs=[("user", tmp_path / "empty")])
    message = str(error.value)
    assert "poseapp models download es" in message and "\n" not in message
    assert "POSEAPP_VOSK_MODEL" in message


def test_standard_search_dirs(tmp_path, monkeypatch):
    monkeypatch.setenv("VOSK_MODEL_PATH", str(tmp_path / "vmp"))
    dirs = search_dirs()
    repo_models = Path(models.__file__).resolve().parents[2] / "models"
    assert dirs[0] == ("project", repo_models)  # this checkout has models/
    assert ("user", tmp_path / "xdg" / "poseapp" / "models") in dirs
    assert ("vosk", tmp_path / "vmp") in dirs
    assert ("vosk", Path("/usr/share/vosk")) in dirs
    assert dirs[-1] == ("vosk", tmp_path / "home" / ".cache" / "vosk")
    cached = make_model(tmp_path / "home" / ".cache" / "vosk", "vosk-model-small-en-us-0.15")
    assert resolve_model(None, "en") == cached
    static = make_model(
        tmp_path / "home" / ".cache" / "vosk",
        "vosk-model-en-us-0.22",
        {"am/final.mdl": b"m", "conf/model.conf": b"", "graph/HCLG.fst": b"x"},
    )
    found = {m.path: m for m in find_models()}
    assert found[cached].grammar_capable and found[cached].source == "vosk"
    assert not found[static].grammar_capable


def test_real_download_attempt(tmp_path):
    """Offline (this machine): fails fast in one line, leaving nothing behind.
    With network: really installs the model (about 40 MB)."""
    target = tmp_path / "dl"
    started = time.monotonic()
    try:
        path = download("es", target, timeout=5, progress=lambda done, total: None)
    except ModelDownloadError as exc:
        assert time.monotonic() - started < 12
        message = str(exc)
        assert message.startswith(f"cannot download https://alphacephei.com/vosk/models/{ES}.zip")
        assert "--zip FILE" in message and "\n" not in message
        assert list(target.iterdir()) == []
    else:
        assert path == target / ES and not models.model_problems(path)
        assert models.is_grammar_capable(path)


def test_unreachable_server_is_one_line(tmp_path):
    with pytest.raises(ModelDownloadError, match="cannot download http://127.0.0.1:9/") as error:
        download("en", tmp_path, url="http://127.0.0.1:9/m.zip", timeout=2)
    assert "\n" not in str(error.value)


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args: object) -> None:
        pass


@pytest.fixture
def http_folder(tmp_path):
    served = tmp_path / "served"
    served.mkdir()
    handler = lambda *a, **k: _Quiet(*a, directory=str(served), **k)  # noqa: E731
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield served, f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


def test_download_over_http_verifies_and_installs_atomically(tmp_path, http_folder):
    served, base = http_folder
    make_zip(served / f"{ES}.zip")
    seen: list[tuple[int, int | None]] = []
    target = tmp_path / "models"
    path = download("es", target, url=f"{base}/{ES}.zip", progress=lambda d, t: seen.append((d, t)))
    assert path == target / ES
    assert (path / "graph" / "Gr.fst").read_bytes() == MODEL_FILES["graph/Gr.fst"]
    assert sorted(p.name for p in target.iterdir()) == [ES]  # no temp dir, no zip left
    total = (served / f"{ES}.zip").stat().st_size
    assert seen[0] == (0, total) and seen[-1] == (total, total)
    assert download("es", target, url=f"{base}/missing.zip") == path  # already installed
    assert resolve_model(None, "es", dirs=[("project", target)]) == path


def test_download_http_error_and_tiny_response(tmp_path, http_folder):
    served, base = http_folder
    with pytest.raises(ModelDownloadError, match="HTTP 404"):
        download("es", tmp_path / "a", url=f"{base}/nothing.zip")
    (served / "tiny.zip").write_bytes(b"<html>not here</html>")
    with pytest.raises(ModelDownloadError, match="only 21 bytes"):
        download("es", tmp_path / "b", url=f"{base}/tiny.zip")
    assert list((tmp_path / "b").iterdir()) == []


def corrupt(path: Path) -> Path:
    data = bytearray(path.read_bytes())
    offset = data.index(b"/README") + 10_000  # inside that (random, stored-size) member
    data[offset] ^= 0xFF
    path.write_bytes(bytes(data))
    return path


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda p: corrupt(make_zip(p)), "corrupt|not a valid zip"),
        (
            lambda p: make_zip(
                p, files={"am/final.mdl": b"m", "conf/a": b"", "graph/HCLG.fst": b""}
            ),
            r"not a grammar-capable Vosk model .*graph/HCLr.fst, graph/Gr.fst",
        ),
        (lambda p: make_zip(p, name="vosk-model-other"), "missing am/final.mdl"),
        (lambda p: (p.write_bytes(b"PK\x03\x04garbage"), p)[1], "not a valid zip"),
    ],
)
def test_bad_zips_are_rejected_and_leave_nothing(tmp_path, build, message):
    zip_path = build(tmp_path / "m.zip")
    target = tmp_path / "models"
    with pytest.raises(ModelDownloadError, match=message):
        download("es", target, zip_file=zip_path)
    assert list(target.iterdir()) == []


def test_zip_with_unsafe_paths_is_rejected(tmp_path):
    zip_path = make_zip(tmp_path / "m.zip")
    with zipfile.ZipFile(zip_path, "a") as archive:
        archive.writestr("../escape.txt", b"x")
    with pytest.raises(ModelDownloadError, match="unsafe path"):
        download("es", tmp_path / "models", zip_file=zip_path)
    assert not (tmp_path / "escape.txt").exists()


def test_cli_list_and_download(tmp_path, capsys, monkeypatch):
    target = tmp_path / "m"
    good_zip = make_zip(tmp_path / "z.zip")
    assert main(f"models download es --dir {target} --zip {good_zip}".split()) == 0
    assert f"model ready: {target / ES}" in capsys.readouterr().out
    monkeypatch.setenv(models.ENV_VAR, str(target / ES))
    assert main(["models", "list"]) == 0
    out = capsys.readouterr().out
    assert f"{target / ES}  [environment, grammar ok]" in out
    assert "Searched:" in out and str(tmp_path / "home" / ".cache" / "vosk") in out
    absent = tmp_path / "absent.zip"
    assert main(f"models download es --dir {target / 'x'} --zip {absent}".split()) == 2
    err = capsys.readouterr().err
    assert err.startswith("poseapp: ") and "no such file" in err and err.count("\n") == 1
