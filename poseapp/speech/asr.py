"""Grammar-constrained speech recognition with Vosk.

``VoskRecognizer`` turns 16 kHz mono int16 audio into ``SpeechStart`` / ``Utterance``
events. All times are on the audio's own clock: samples fed so far divided by the
rate (plus an optional ``t0``). Vosk's word times are cumulative over the stream (they
do not reset per result), so they are on that same clock.

``SpeechStart(t)`` comes when Vosk's partial result first shows a word: ``t`` is that
moment on the audio clock (typically near the end of the first word), so a session can
stop using frames before the command is complete. The ``Utterance`` that follows holds
the exact start and end from Vosk's word times.

Vosk's C-level log goes straight to file descriptor 2; ``silence_vosk_logs()`` runs
before any model is created so it never reaches the terminal or the TUI.

``Hypothesis(t, text, since)`` comes once per partial text that has stayed the same for
``stable_partial`` seconds of audio (the early commit: the labeler may take a command from
it before the endpointer ends the utterance). Partial results have no word times; ``since``,
the audio time the partial last changed, stands in for the end of its last word.

Endpointing (when Vosk decides an utterance is over) is a setting, ``EndpointDelays``:
vosk 0.3.45 has no ``SetEndpointerDelays``; Kaldi's endpoint rules are read from the
model's ``conf/model.conf``. ``SpeechModel.load`` therefore loads a *tuned view* of the
model: a folder in the user's cache whose entries link to the installed model's, except
``conf/model.conf``, which is a copy with the chosen ``--endpoint.ruleN.min-trailing-
silence`` values. The installed model is never modified.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from poseapp import defaults
from poseapp.errors import PoseappError
from poseapp.events import Hypothesis, SpeechStart, Utterance
from poseapp.paths import cache_dir

#: Kaldi severities: warning -1, error -2, assert -3. Below all of them = silent.
VOSK_SILENT_LEVEL = -10
BYTES_PER_SAMPLE = 2
#: Audio goes to Vosk in pieces of exactly this length. Vosk checks its endpointer once
#: per call (a long buffer would merge utterances), and its results depend on the split.
PIECE_SECONDS = 0.1

SpeechEvent = SpeechStart | Hypothesis | Utterance


class AsrError(PoseappError):
    """A speech model or grammar problem, with a one-line message for the user."""


class GrammarNotSupported(AsrError):
    """The model has a static graph (HCLG.fst): Vosk cannot constrain it to a grammar."""


_logs_silenced = False


def silence_vosk_logs() -> None:
    """Stop Vosk/Kaldi writing to the C-level stderr (idempotent; call before any Model)."""
    global _logs_silenced
    if _logs_silenced:
        return
    import vosk

    vosk.SetLogLevel(VOSK_SILENT_LEVEL)
    _logs_silenced = True


def model_problems(path: str | Path) -> list[str]:
    """What is missing for ``path`` to be a Vosk model directory (empty list = looks fine)."""
    root = Path(path)
    if not root.is_dir():
        return [f"{root} is not a directory"]
    problems = []
    if not (root / "am" / "final.mdl").is_file():
        problems.append("no am/final.mdl")
    if not (root / "conf").is_dir():
        problems.append("no conf/")
    graph = root / "graph"
    if not ((graph / "HCLr.fst").is_file() or (graph / "HCLG.fst").is_file()):
        problems.append("no graph/HCLr.fst or graph/HCLG.fst")
    return problems


def supports_grammar(path: str | Path) -> bool:
    """True when the model has a runtime graph (graph/HCLr.fst + graph/Gr.fst)."""
    graph = Path(path) / "graph"
    return (graph / "HCLr.fst").is_file() and (graph / "Gr.fst").is_file()


@dataclass(frozen=True)
class EndpointDelays:
    """Seconds of trailing silence after which Kaldi's endpoint rules end an utterance.

    ``rule2``: the decoder is confident it reached the end of a phrase (relative cost < 2);
    ``rule3``: fairly confident (relative cost < 8); ``rule4``: in any case. Vosk's models
    ship 0.5 / 1.0 / 2.0; poseapp's default (``defaults.ENDPOINT_DELAYS``) is shorter:
    measured in bench/asr_latency.py (BENCHMARKS.md).
    """

    rule2: float = defaults.ENDPOINT_DELAYS[0]
    rule3: float = defaults.ENDPOINT_DELAYS[1]
    rule4: float = defaults.ENDPOINT_DELAYS[2]

    def __post_init__(self) -> None:
        values = (self.rule2, self.rule3, self.rule4)
        if not all(0.0 < v <= 10.0 for v in values) or list(values) != sorted(values):
            raise ValueError(
                "endpoint delays must be increasing seconds in (0, 10]: "
                + "/".join(f"{v:g}" for v in values)
            )

    @classmethod
    def parse(cls, text: str) -> EndpointDelays:
        """``"0.2,0.7,1.2"`` -> EndpointDelays; ValueError with a one-line reason."""
        try:
            values = [float(v) for v in text.replace("/", ",").split(",")]
        except ValueError:
            raise ValueError(f"endpoint delays must be three numbers like 0.2,0.7,1.2: {text!r}") from None
        if len(values) != 3:
            raise ValueError(f"endpoint delays must be three numbers like 0.2,0.7,1.2: {text!r}")
        return cls(*values)

    @property
    def join_window(self) -> float:
        """The labeler's join window that goes with these delays (``defaults.join_window_for``)."""
        return defaults.join_window_for(self.rule4)

    def options(self) -> dict[str, str]:
        return {
            f"--endpoint.rule{n}.min-trailing-silence": f"{v:g}"
            for n, v in ((2, self.rule2), (3, self.rule3), (4, self.rule4))
        }


def model_conf_with(conf_text: str, delays: EndpointDelays) -> str:
    """``conf/model.conf`` text with the endpoint rules' trailing silences replaced (or added)."""
    wanted = delays.options()
    lines = []
    for line in conf_text.splitlines():
        key = line.split("=", 1)[0].strip()
        if key not in wanted:
            lines.append(line)
    lines += [f"{key}={value}" for key, value in wanted.items()]
    return "\n".join(lines) + "\n"


def tuned_cache_dir() -> Path:
    """Where tuned model views live: ``$XDG_CACHE_HOME/poseapp/vosk`` (~/.cache/...)."""
    return cache_dir("vosk")


def tuned_model_dir(path: str | Path, delays: EndpointDelays) -> Path:
    """A folder that is the model at ``path`` with ``delays`` in its conf/model.conf.

    Every other entry is a symbolic link to the installed model (nothing large is copied).
    Made once per model and delays (atomically: a temporary folder renamed), in the cache,
    or in a temporary folder when the cache is not writable.
    """
    root = Path(path).resolve()
    conf = (root / "conf" / "model.conf").read_text(encoding="utf-8")
    text = model_conf_with(conf, delays)
    key = hashlib.sha256(f"{root}\n{text}".encode()).hexdigest()[:16]
    for base in (tuned_cache_dir(), Path(tempfile.gettempdir()) / f"poseapp-vosk-{os.getuid()}"):
        target = base / f"{root.name}-{key}"
        if (target / "conf" / "model.conf").is_file():
            return target
        try:
            base.mkdir(parents=True, exist_ok=True)
            staging = Path(tempfile.mkdtemp(prefix=".tuning-", dir=base))
            for entry in root.iterdir():
                if entry.name != "conf":
                    (staging / entry.name).symlink_to(entry)
            (staging / "conf").mkdir()
            for entry in (root / "conf").iterdir():
                if entry.name != "model.conf":
                    (staging / "conf" / entry.name).symlink_to(entry)
            (staging / "conf" / "model.conf").write_text(text, encoding="utf-8")
            try:
                staging.rename(target)
            except OSError:  # made meanwhile by another process: use theirs
                import shutil

                shutil.rmtree(staging, ignore_errors=True)
            if (target / "conf" / "model.conf").is_file():
                remove_orphaned_views(base)
                return target
        except OSError:
            continue
    raise AsrError(f"cannot prepare the speech model {root} with endpoint delays {delays}")


def remove_orphaned_views(base: Path) -> list[Path]:
    """Delete the tuned views in ``base`` whose model is gone (their links dangle).

    Run when a new view is made, so views of moved, deleted or temporary models do not pile
    up in the cache. A view being made by another process (``.tuning-*``) is left alone.
    """
    import shutil

    removed = []
    for view in base.iterdir() if base.is_dir() else ():
        if view.name.startswith(".") or not view.is_dir() or view.is_symlink():
            continue
        links = [entry for entry in view.iterdir() if entry.is_symlink()]
        if links and not any(entry.exists() for entry in links):
            shutil.rmtree(view, ignore_errors=True)
            removed.append(view)
    return removed


@dataclass
class SpeechModel:
    """A loaded Vosk model and where it came from. Load once: it is large (Korean: 250 MB)."""

    path: Path
    vosk_model: Any
    load_seconds: float = 0.0
    grammar_capable: bool = True
    endpoint: EndpointDelays | None = None

    @classmethod
    def load(cls, path: str | Path, require_grammar: bool = True,
             endpoint: EndpointDelays | None = EndpointDelays()) -> SpeechModel:
        """Check the directory, then load it quietly. Raises ``AsrError`` with one line.

        ``require_grammar``: refuse a static-graph model before spending time loading it.
        ``endpoint``: the endpoint delays (default: poseapp's); None keeps the model's own.
        """
        root = Path(path).expanduser()
        problems = model_problems(root)
        if problems:
            raise AsrError(f"{root} is not a Vosk model: {', '.join(problems)}")
        if require_grammar and not supports_grammar(root):
            raise GrammarNotSupported(_static_graph_message(root))
        silence_vosk_logs()
        import vosk

        started = time.perf_counter()
        folder = root
        if endpoint is not None and (root / "conf" / "model.conf").is_file():
            try:
                folder = tuned_model_dir(root, endpoint)
            except OSError as exc:
                raise AsrError(f"cannot read {root}/conf/model.conf ({exc})") from None
        try:
            model = vosk.Model(str(folder))
        except Exception as exc:  # vosk raises a bare Exception("Failed to create a model")
            raise AsrError(f"Vosk could not load the model at {root} ({exc})") from None
        return cls(root, model, time.perf_counter() - started, supports_grammar(root), endpoint)

    def has_word(self, word: str) -> bool:
        """Whether the model's vocabulary contains ``word``."""
        return self.vosk_model.vosk_model_find_word(word) != -1


def _static_graph_message(path: Path) -> str:
    return (
        f"the model at {path} has a static graph (graph/HCLG.fst) and cannot take a grammar: "
        "use a model with graph/HCLr.fst and graph/Gr.fst (the vosk-model-small-* models)"
    )


def _as_speech_model(model: str | Path | SpeechModel | Any) -> SpeechModel:
    if isinstance(model, SpeechModel):
        return model
    if isinstance(model, (str, Path)):
        return SpeechModel.load(model)
    # A bare vosk.Model: its directory is unknown, so the graph check is skipped.
    return SpeechModel(Path("?"), model, 0.0, True)


def _phrases_of(grammar: Sequence[str] | Any) -> list[str]:
    phrases = getattr(grammar, "phrases", grammar)
    if isinstance(phrases, str):
        raise TypeError("phrases must be a list of strings, not one string")
    return [" ".join(str(p).split()) for p in phrases if str(p).strip()]


@dataclass
class GrammarCheck:
    """Which phrases the model can hear; phrases with unknown words are left out."""

    phrases: list[str]
    dropped: list[str] = field(default_factory=list)
    missing_words: list[str] = field(default_factory=list)


def check_phrases(model: SpeechModel, phrases: Sequence[str]) -> GrammarCheck:
    """Split ``phrases`` into those whose every word the model knows, and the rest.

    Vosk would silently skip an unknown word inside a phrase, which changes its meaning
    ("de pie girado a la derecha" minus one word), so such phrases are dropped whole.
    """
    kept, dropped, missing = [], [], []
    known: dict[str, bool] = {}
    for phrase in phrases:
        unknown = [w for w in phrase.split() if not known.setdefault(w, model.has_word(w))]
        if unknown:
            dropped.append(phrase)
            missing.extend(w for w in unknown if w not in missing)
        else:
            kept.append(phrase)
    return GrammarCheck(kept, dropped, missing)


class VoskRecognizer:
    """Grammar-constrained streaming recognizer over Vosk's ``KaldiRecognizer``.

    ``model``: a model directory, a ``SpeechModel`` (share one across recognizers) or a
    ``vosk.Model``. ``grammar``: a list of phrases or anything with ``.phrases``
    (``poseapp.speech.grammar.Grammar``). ``strict=True`` raises when a phrase has a
    word the model does not know; otherwise such phrases are dropped and listed in
    ``.grammar_check``. ``t0`` is the session time of the first sample.
    """

    def __init__(
        self,
        model: str | Path | SpeechModel | Any,
        grammar: Sequence[str] | Any,
        sample_rate: int = 16000,
        *,
        strict: bool = False,
        t0: float = 0.0,
        track_partials: bool = False,
        stable_partial: float | None = defaults.EARLY_COMMIT_SECONDS,
    ) -> None:
        self.model = _as_speech_model(model)
        if stable_partial is not None and not 0.0 < stable_partial <= 5.0:
            raise ValueError(f"stable_partial must be seconds in (0, 5], got {stable_partial}")
        #: Seconds a partial result must stay unchanged to be reported as a ``Hypothesis``
        #: (None: never; the early commit is off).
        self.stable_partial = stable_partial
        #: Keep ``partial`` (Vosk's current hypothesis) and ``partial_since`` (audio time it
        #: last changed) up to date after every piece; otherwise partials are read only
        #: until speech starts (each read costs a traceback in Vosk).
        self.track_partials = track_partials or stable_partial is not None
        self.partial = ""
        self.partial_since = 0.0
        self._reported = False  # the current partial was reported as a Hypothesis
        if not self.model.grammar_capable:
            raise GrammarNotSupported(_static_graph_message(self.model.path))
        phrases = _phrases_of(grammar)
        if not phrases:
            raise AsrError("the grammar has no phrases")
        self.grammar_check = check_phrases(self.model, phrases)
        if self.grammar_check.dropped and (strict or not self.grammar_check.phrases):
            raise AsrError(
                "the speech model does not know the grammar word(s) "
                + ", ".join(repr(w) for w in self.grammar_check.missing_words)
            )
        vocabulary = list(self.grammar_check.phrases)
        if self.model.has_word("[unk]"):
            vocabulary.append("[unk]")  # lets Vosk say "not in the grammar" instead of guessing
        self.phrases = vocabulary
        self.sample_rate = int(sample_rate)
        self.t0 = float(t0)
        import vosk

        self._recognizer = vosk.KaldiRecognizer(
            self.model.vosk_model, self.sample_rate, json.dumps(vocabulary, ensure_ascii=False)
        )
        self._recognizer.SetWords(True)
        # No SetPartialWords: with it Vosk holds partial text back by a second or more.
        self._samples = 0
        self._piece_bytes = int(self.sample_rate * PIECE_SECONDS) * BYTES_PER_SAMPLE
        self._pending = bytearray()
        self._in_speech = False
        self._speech_start = 0.0

    @property
    def time(self) -> float:
        """Session time of the end of the audio fed so far."""
        return self.t0 + self._samples / self.sample_rate

    def feed(self, pcm: bytes) -> list[SpeechEvent]:
        """Feed int16 mono samples at ``sample_rate``; return the events they completed.

        Audio goes to Vosk in fixed 0.1 s pieces whatever the caller's chunking (a
        remainder waits for the next call): Vosk's i-vector and endpointing depend on how
        audio is split, so this keeps results independent of the source's block size.
        """
        self._pending.extend(pcm)
        events: list[SpeechEvent] = []
        while len(self._pending) >= self._piece_bytes:
            events.extend(self._accept(bytes(self._pending[: self._piece_bytes])))
            del self._pending[: self._piece_bytes]
        return events

    def finish(self) -> list[SpeechEvent]:
        """End of audio: decode the remainder and flush what Vosk holds (``FinalResult``)."""
        usable = len(self._pending) - len(self._pending) % BYTES_PER_SAMPLE
        events = self._accept(bytes(self._pending[:usable])) if usable else []
        self._pending.clear()
        return events + self._final(self._recognizer.FinalResult())

    def _accept(self, chunk: bytes) -> list[SpeechEvent]:
        self._samples += len(chunk) // BYTES_PER_SAMPLE
        if self._recognizer.AcceptWaveform(chunk):
            self.partial, self._reported = "", False
            return self._final(self._recognizer.Result())
        if self._in_speech and not self.track_partials:
            return []  # already announced: no need for Vosk to trace back a partial
        return self._partial(self._recognizer.PartialResult())

    def _partial(self, raw: str) -> list[SpeechEvent]:
        """SpeechStart at the audio time the first partial word shows up (once per utterance);
        Hypothesis once a partial text has stayed ``stable_partial`` seconds."""
        text = " ".join(json.loads(raw).get("partial", "").split())
        if text != self.partial:
            self.partial, self.partial_since, self._reported = text, self.time, False
        if not text:
            return []
        events: list[SpeechEvent] = []
        if not self._in_speech:
            self._in_speech, self._speech_start = True, self.time
            events.append(SpeechStart(self._speech_start))
        if (self.stable_partial is not None and not self._reported
                and self.time - self.partial_since >= self.stable_partial - 1e-9):
            self._reported = True
            events.append(Hypothesis(self.time, text, self.partial_since))
        return events

    def _final(self, raw: str) -> list[SpeechEvent]:
        result = json.loads(raw)
        words = tuple(
            (str(w["word"]), self.t0 + float(w["start"]), self.t0 + float(w["end"]))
            for w in result.get("result", [])
        )
        text = " ".join(result.get("text", "").split())
        events: list[SpeechEvent] = []
        if words and text:
            start, end = words[0][1], words[-1][2]
            if not self._in_speech:
                events.append(SpeechStart(start))
            events.append(Utterance(start, end, text, words))
        elif self._in_speech:
            # A partial was announced but the final result is empty: close the stretch.
            events.append(Utterance(self._speech_start, self.time, "", ()))
        self._in_speech = False
        return events


def recognize_pcm(recognizer: VoskRecognizer, pcm: bytes) -> list[SpeechEvent]:
    """Decode a whole buffer as fast as possible (as a 0.1 s stream), then finish."""
    return recognizer.feed(pcm) + recognizer.finish()
