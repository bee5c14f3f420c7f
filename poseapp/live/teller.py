"""Teller: pose events -> sentences in the grammar's language -> speech, never blocking.

Sentences (``sentence``) come from the label's semantics (position, action, direction):

- es: ``STAND_TURNED_LEFT`` -> "Estás de pie y girado a la izquierda". With several users
  the sentence names the person and agrees with the noun "persona" (feminine in Spanish,
  whoever the person is): "La persona 2 está sentada y girada a la derecha".
  ``UNKNOWN`` -> "No reconozco la postura" ("... de la persona 2").
- en: "You are standing and turned to the left" / "Person 2 is sitting and pointing forward".
- ko: "서서 왼쪽을 보고 있어요" / "2번 사람은 ...".

A lost user is silent by default (``say_lost=True`` says "Ya no te veo" / "La persona 2 se
ha ido"). Once a second user has been announced in a session, every later sentence names
the person (so the form does not switch back and forth).

``Teller`` owns ONE worker thread that runs the backend. ``announce(event)`` returns at
once. While the backend is busy, only the newest pending announcement per user is kept
(older pending ones of that user are dropped, see ``dropped``). A pose is said again for a
user only after that user left it: an event equal to what was last said (or is being said)
for the user cancels that user's pending announcement instead of queueing a repeat.

Backends: :class:`SpeakBackend` (pyttsx3 + espeak-ng, played through aplay; a failed
playback, e.g. no sound card, switches the teller to text with one notice),
:class:`WavBackend` (pyttsx3 ``save_to_file``, one WAV per announcement named by sequence,
time and user), :class:`PrintBackend` (text only). pyttsx3 rules followed: one engine, used
from the worker thread only, one utterance per ``runAndWait()`` (it keeps only the last
queued utterance, and re-runs stale text), calls serialised process-wide because espeak-ng
is a process-wide library. Without espeak-ng or a voice for the language the teller prints
one notice and falls back to text (``notice``), it never crashes.
"""

from __future__ import annotations

import contextlib
import io
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple, Protocol, TextIO

from poseapp.errors import DeviceUnavailable
from poseapp.events import UNKNOWN, PoseEvent, is_composed, label_words, split_label

LANGUAGES = ("es", "en", "ko")

_ES_POSITION = {"SIT": ("sentado", "sentada"), "STAND": ("de pie", "de pie")}
_ES_ACTION = {"TURNED": ("girado", "girada"), "LOOKING": ("mirando", "mirando"),
              "POINTING": ("señalando", "señalando")}
_ES_DIRECTION = {"LEFT": "a la izquierda", "RIGHT": "a la derecha", "FORWARD": "al frente"}
_EN_POSITION = {"SIT": "sitting", "STAND": "standing"}
_EN_ACTION = {"TURNED": "turned", "LOOKING": "looking", "POINTING": "pointing"}
_EN_DIRECTION = {"LEFT": "to the left", "RIGHT": "to the right", "FORWARD": "forward"}
_KO_POSITION = {"SIT": "앉아서", "STAND": "서서"}
_KO_DIRECTION = {"LEFT": "왼쪽", "RIGHT": "오른쪽", "FORWARD": "앞"}
_KO_ACTION = {"TURNED": "{d}으로 돌아 있어요", "LOOKING": "{d}을 보고 있어요",
              "POINTING": "{d}을 가리키고 있어요"}


def _language(language: str) -> str:
    code = language.lower().replace("_", "-").split("-")[0]
    if code not in LANGUAGES:
        raise ValueError(f"no sentences for language {language!r}: choose one of {', '.join(LANGUAGES)}")
    return code


def sentence(label: str | None, language: str = "es", user: int | None = None,
             several: bool = False, phrases: dict[str, str] | None = None) -> str:
    """The sentence for a pose label, ``UNKNOWN``, or None (the user was lost).

    A label outside the 18 position/action/direction poses (a grammar's own vocabulary) is
    said with its words: ``phrases[label]`` (the grammar's phrase) or the label's words.
    """
    lang = _language(language)
    named = several and user is not None
    if label is None:
        return {
            "es": f"La persona {user} se ha ido" if named else "Ya no te veo",
            "en": f"Person {user} has left" if named else "I cannot see you any more",
            "ko": f"{user}번 사람이 안 보여요" if named else "이제 안 보여요",
        }[lang]
    if label == UNKNOWN:
        return {
            "es": f"No reconozco la postura de la persona {user}" if named
            else "No reconozco la postura",
            "en": f"I do not recognise the pose of person {user}" if named
            else "I do not recognise the pose",
            "ko": f"{user}번 사람의 자세를 모르겠어요" if named else "자세를 모르겠어요",
        }[lang]
    if not is_composed(label):
        words = (phrases or {}).get(label) or label_words(label)
        if not named:
            return words
        return {"es": f"La persona {user}: {words}", "en": f"Person {user}: {words}",
                "ko": f"{user}번 사람: {words}"}[lang]
    position, action, direction = split_label(label)
    if lang == "es":
        g = 1 if named else 0
        rest = f"{_ES_POSITION[position][g]} y {_ES_ACTION[action][g]} {_ES_DIRECTION[direction]}"
        return f"La persona {user} está {rest}" if named else f"Estás {rest}"
    if lang == "en":
        rest = f"{_EN_POSITION[position]} and {_EN_ACTION[action]} {_EN_DIRECTION[direction]}"
        return f"Person {user} is {rest}" if named else f"You are {rest}"
    rest = f"{_KO_POSITION[position]} {_KO_ACTION[action].format(d=_KO_DIRECTION[direction])}"
    return f"{user}번 사람은 {rest}" if named else rest


# --- backends -----------------------------------------------------------------------------


class BackendUnavailable(DeviceUnavailable):
    """The speech backend cannot run here (no espeak-ng, no voice for the language...)."""


class Backend(Protocol):
    """Runs in the teller's worker thread only."""

    def open(self) -> None: ...

    def render(self, text: str, seq: int, t: float, user: int) -> Path | None: ...

    def close(self) -> None: ...


@dataclass
class PrintBackend:
    """Text only: one line per announcement."""

    stream: TextIO | None = None  # None: sys.stdout at the time of writing

    def open(self) -> None:
        pass

    def render(self, text: str, seq: int, t: float, user: int) -> Path | None:
        out = self.stream or sys.stdout
        out.write(f"[{t:8.3f}] {text}\n")
        out.flush()
        return None

    def close(self) -> None:
        pass


# espeak-ng is one process-wide library and pyttsx3 keeps one engine per process: every
# use of it goes through this lock.
_ENGINE_LOCK = threading.Lock()


def find_voice(voices, language: str) -> str | None:
    """Id of the espeak-ng voice for ``language`` ("es" -> "roa/es"), or None."""
    lang = language.lower()
    best: tuple[int, str] | None = None
    for v in voices:
        langs = [str(x).lower() for x in (getattr(v, "languages", None) or [])]
        vid = str(v.id)
        rank = None
        if lang in langs:
            rank = 0
        elif vid.lower().rsplit("/", 1)[-1] == lang:
            rank = 1
        elif any(x.startswith(lang + "-") for x in langs):
            rank = 2
        if rank is not None and (best is None or rank < best[0]):
            best = (rank, vid)
    return None if best is None else best[1]


class _Pyttsx3Chatter(io.TextIOBase):
    """sys.stdout stand-in that drops pyttsx3's "Audio saved to ..." line (its espeak driver
    prints it on every save_to_file, from espeak's callback thread) and forwards the rest."""

    PREFIX = "Audio saved to "

    def __init__(self, target: TextIO) -> None:
        self.target = target
        self._drop_newline = False

    def write(self, s: str) -> int:
        if s.startswith(self.PREFIX):
            self._drop_newline = not s.endswith("\n")
            return len(s)
        if self._drop_newline and s == "\n":
            self._drop_newline = False
            return len(s)
        self._drop_newline = False
        return self.target.write(s)

    def flush(self) -> None:
        self.target.flush()


@contextlib.contextmanager
def _quiet_pyttsx3():
    original = sys.stdout
    quiet = _Pyttsx3Chatter(original)
    sys.stdout = quiet
    try:
        yield
    finally:
        if sys.stdout is quiet:
            sys.stdout = original


@dataclass
class _Pyttsx3Backend:
    language: str = "es"
    voice: str | None = None  # espeak-ng voice id; None: found from the language
    rate: int | None = None  # words per minute; None: pyttsx3's default

    def open(self) -> None:
        try:
            import pyttsx3

            with _ENGINE_LOCK:
                self._engine = pyttsx3.init("espeak")
                voices = self._engine.getProperty("voices")
        except Exception as exc:  # pyttsx3 raises RuntimeError/OSError/ImportError variants
            raise BackendUnavailable(f"espeak-ng speech is unavailable ({exc})") from exc
        if self.voice is None:
            self.voice = find_voice(voices, _language(self.language))
            if self.voice is None:
                raise BackendUnavailable(f"espeak-ng has no voice for language {self.language!r}")

    def _run(self, queue_utterance: Callable[[object], None]) -> None:
        engine = self._engine
        with _ENGINE_LOCK:
            engine.setProperty("voice", self.voice)
            if self.rate is not None:
                engine.setProperty("rate", self.rate)
            driver = getattr(getattr(engine, "proxy", None), "_driver", None)
            queue_utterance(engine)
            with _quiet_pyttsx3():
                engine.runAndWait()  # exactly one utterance per loop
            if driver is not None and hasattr(driver, "_save_file"):
                driver._save_file = None  # pyttsx3 2.99 would save the next say() too

    def close(self) -> None:
        self._engine = None


class SpeakBackend(_Pyttsx3Backend):
    """Speak aloud: pyttsx3's espeak-ng driver synthesises (``save_to_file`` to a temporary
    WAV) and ``aplay`` plays it, as pyttsx3's own ``say()`` does on Linux, but with aplay's
    errors captured (no ALSA noise over the TUI) and reported: a failed playback (no sound
    card) raises :class:`BackendUnavailable` and the teller falls back to text."""

    def open(self) -> None:
        self._aplay = shutil.which("aplay")
        if self._aplay is None:
            raise BackendUnavailable("aplay is not installed (Debian package alsa-utils)")
        super().open()

    def render(self, text: str, seq: int, t: float, user: int) -> Path | None:
        with tempfile.TemporaryDirectory(prefix="poseapp-say-") as tmp:
            path = Path(tmp) / "say.wav"
            self._run(lambda engine: engine.save_to_file(text, str(path)))
            played = subprocess.run([self._aplay, "-q", str(path)], capture_output=True,
                                    text=True, check=False)
        if played.returncode != 0:
            lines = (played.stderr or "").strip().splitlines()
            raise BackendUnavailable(f"aplay cannot play ({lines[-1] if lines else played.returncode})")
        return None


@dataclass
class WavBackend(_Pyttsx3Backend):
    """Write each announcement to ``directory/NNNN_tSSSS.SSS_uU.wav`` (22.05 kHz mono)."""

    directory: Path = Path(".")

    def open(self) -> None:
        self.directory = Path(self.directory)
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BackendUnavailable(f"cannot write WAVs to {self.directory}: {exc}") from exc
        super().open()

    def render(self, text: str, seq: int, t: float, user: int) -> Path | None:
        path = self.directory / f"{seq:04d}_t{t:08.3f}_u{user}.wav"
        self._run(lambda engine: engine.save_to_file(text, str(path)))
        if not path.is_file():
            raise RuntimeError(f"espeak-ng wrote no WAV for {text!r}")
        return path


def make_backend(no_voice: bool = False, voice_out: Path | str | None = None,
                 language: str = "es", voice: str | None = None, rate: int | None = None):
    """The backend for the CLI flags ``--no-voice`` / ``--voice-out DIR`` (default: speak)."""
    if no_voice:
        return PrintBackend()
    if voice_out is not None:
        return WavBackend(language=language, voice=voice, rate=rate, directory=Path(voice_out))
    return SpeakBackend(language=language, voice=voice, rate=rate)


# --- the teller ---------------------------------------------------------------------------


class Spoken(NamedTuple):
    t: float
    user: int
    text: str
    path: Path | None


@dataclass
class _Pending:
    seq: int
    t: float
    user: int
    label: str | None
    text: str


class Teller:
    """Announce pose events through ``backend`` in one worker thread, never blocking.

    ``language`` picks the sentences (the grammar's language). ``several`` forces naming the
    person; otherwise it switches on for good once a second user is announced. ``echo``, if
    given, is called with each text in the worker thread when it is rendered (the speaking
    backends do not print). ``notice`` holds the one-line reason when the backend could not
    start and the teller fell back to text output. ``keep_all=True`` (for runs faster than
    real time, e.g. a recorded file written to ``--voice-out``) renders every change in
    order instead of keeping only the newest pending one per user; the repeat rule holds.
    ``fallback_stream`` is where the text fallback writes (default stdout); a front end that
    already shows every sentence passes ``os.devnull`` opened for writing.
    """

    def __init__(self, backend: Backend | None = None, language: str = "es",
                 several: bool = False, say_lost: bool = False,
                 echo: Callable[[str], None] | None = None,
                 notice_stream: TextIO | None = None, open_timeout: float = 10.0,
                 keep_all: bool = False, fallback_stream: TextIO | None = None,
                 phrases: dict[str, str] | None = None) -> None:
        self.language = _language(language)
        self.phrases = dict(phrases or {})  # label -> words, for labels outside the 18
        self._fallback_stream = fallback_stream
        self.keep_all = keep_all
        self._last_queued: dict[int, str] = {}
        self.backend: Backend = backend if backend is not None else SpeakBackend(language=language)
        self.several = several
        self.say_lost = say_lost
        self.echo = echo
        self.notice: str | None = None
        self.spoken: list[Spoken] = []
        self.dropped: list[tuple[float, int, str]] = []
        self.errors: list[str] = []
        self._notice_stream = notice_stream
        self._pending: OrderedDict[int, _Pending] = OrderedDict()
        self._said: dict[int, str | None] = {}  # per user: last label said or being said
        self._seen_users: set[int] = set()
        self._seq = 0
        self._busy = False
        self._closing = False
        self._cond = threading.Condition()
        self._opened = threading.Event()
        self._thread = threading.Thread(target=self._worker, name="poseapp-teller", daemon=True)
        self._thread.start()
        self._opened.wait(open_timeout)

    # frame path ---------------------------------------------------------------------------

    def announce(self, event: PoseEvent) -> str | None:
        """Queue the event's sentence; returns it, or None when nothing will be said."""
        if self.keep_all:
            return self._announce_all(event)
        user = event.user
        with self._cond:
            if self._closing:
                return None
            if event.label is None:
                self._seen_users.discard(user)
                self._said.pop(user, None)
                self._drop(user)
                if not self.say_lost:
                    return None
            else:
                self._note_user(user)
                if self._said.get(user) == event.label:
                    self._drop(user)  # back to what was said: no repeat, no stale pending
                    return None
            pending = self._pending.get(user)
            if pending is not None and pending.label == event.label:
                return None  # already waiting to be said
            text = sentence(event.label, self.language, user, self.several, self.phrases)
            self._drop(user)
            self._queue(user, _Pending(self._seq + 1, event.t, user, event.label, text))
            return text

    def _announce_all(self, event: PoseEvent) -> str | None:
        """``keep_all``: every change is rendered, in order (scripted/offline runs)."""
        user = event.user
        with self._cond:
            if self._closing:
                return None
            if event.label is None:
                self._seen_users.discard(user)
                self._last_queued.pop(user, None)
                if not self.say_lost:
                    return None
            else:
                self._note_user(user)
                if self._last_queued.get(user) == event.label:
                    return None
                self._last_queued[user] = event.label
            text = sentence(event.label, self.language, user, self.several, self.phrases)
            self._queue(self._seq + 1, _Pending(self._seq + 1, event.t, user, event.label, text))
            return text

    def _note_user(self, user: int) -> None:
        self._seen_users.add(user)
        if len(self._seen_users) > 1:
            self.several = True

    def _queue(self, key: int, item: _Pending) -> None:
        self._seq = item.seq
        self._pending[key] = item
        self._cond.notify()

    def _drop(self, user: int) -> None:
        old = self._pending.pop(user, None)
        if old is not None:
            self.dropped.append((old.t, old.user, old.text))

    # control ------------------------------------------------------------------------------

    @property
    def busy(self) -> bool:
        with self._cond:
            return self._busy or bool(self._pending)

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Block until everything pending was rendered (tests, end of a script)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._cond:
            while self._busy or self._pending:
                remaining = None if deadline is None else deadline - time.monotonic()
                if remaining is not None and remaining <= 0:
                    return False
                self._cond.wait(remaining)
        return True

    def close(self, timeout: float | None = 30.0) -> None:
        """Render everything pending (all WAVs written), then stop the worker thread."""
        with self._cond:
            self._closing = True
            self._cond.notify_all()
        self._thread.join(timeout)

    def __enter__(self) -> Teller:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # worker thread ------------------------------------------------------------------------

    def _fall_back(self, reason: str) -> None:
        self.notice = f"voice output unavailable, showing text instead: {reason}"
        (self._notice_stream or sys.stderr).write(self.notice + "\n")
        self.backend = PrintBackend(self._fallback_stream)

    def _worker(self) -> None:
        try:
            self.backend.open()
        except Exception as exc:  # degrade, never crash the session
            self._fall_back(str(exc))
        finally:
            self._opened.set()
        while True:
            with self._cond:
                while not self._pending and not self._closing:
                    self._cond.wait()
                if not self._pending:
                    break
                _, item = self._pending.popitem(last=False)
                self._busy = True
                if item.label is not None:
                    self._said[item.user] = item.label
            path = None
            try:
                try:
                    path = self.backend.render(item.text, item.seq, item.t, item.user)
                except BackendUnavailable as exc:  # e.g. no sound card: text from now on
                    self._fall_back(str(exc))
                    path = self.backend.render(item.text, item.seq, item.t, item.user)
                if self.echo is not None:
                    self.echo(item.text)
            except Exception as exc:
                self.errors.append(f"{type(exc).__name__}: {exc}")
            with self._cond:
                self.spoken.append(Spoken(item.t, item.user, item.text, path))
                self._busy = False
                self._cond.notify_all()
        with contextlib.suppress(Exception):
            self.backend.close()
