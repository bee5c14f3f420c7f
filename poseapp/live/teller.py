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

Backends: :class:`SpeakBackend` (espeak-ng synthesises, aplay plays on the default sound
device; a missing device is found when the teller starts, a failed playback later switches
the teller to text; either way with one notice), :class:`WavBackend` (one WAV per
announcement named by sequence, time and user), :class:`Pyttsx3Backend` (either of those
through pyttsx3, where the espeak-ng program is absent: Windows SAPI5, macOS
NSSpeechSynthesizer), :class:`PrintBackend` (text only). Without
espeak-ng or a voice for the language the teller falls back to text with one notice
(``notice``, also given to ``on_notice``), it never crashes.

What was really said: each rendered announcement is a :class:`Spoken` in ``spoken``, with
``played=True`` only when its audio went to a sound device and the playback finished
(``played``); ``on_spoken`` is called with each one (in the worker thread), so a front end
can report "spoken" only when it was.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import subprocess
import sys
import threading
import time
import wave
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple, Protocol, TextIO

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


def parse_voices(listing: str) -> list[tuple[str, str]]:
    """(language, voice file) pairs from ``espeak-ng --voices[=LANG]`` output."""
    voices = []
    for line in listing.splitlines()[1:]:
        parts = line.split()
        if len(parts) >= 5:
            # Pty Language Age/Gender VoiceName File [Other languages]: the name has no spaces
            voices.append((parts[1].lower(), parts[4]))
    return voices


def find_voice(listing: str, language: str) -> str | None:
    """The espeak-ng voice file for ``language`` ("es" -> "roa/es") from a voice listing.

    An exact language first, then a regional variant ("en" -> "gmw/en" for en-gb); MBROLA
    voices (``mb/...``) are skipped: they need the separate mbrola program and data.
    """
    lang = language.lower()
    voices = [(code, file) for code, file in parse_voices(listing) if not file.startswith("mb/")]
    for code, file in voices:
        if code == lang:
            return file
    for code, file in voices:
        if code.startswith(lang + "-"):
            return file
    return None


def _last_line(text: str | bytes, fallback: str) -> str:
    if isinstance(text, bytes):
        text = text.decode(errors="replace")
    lines = [line.strip() for line in text.strip().splitlines() if line.strip()]
    return lines[-1] if lines else fallback


@dataclass
class _EspeakBackend:
    """Synthesis by the espeak-ng program: one process per sentence, its output captured.

    Not pyttsx3: its espeak driver (2.99) finishes ``runAndWait`` before its synthesis
    callback has written the file when the machine is busy (measured here: the first
    sentence of a run under load came out with no WAV, then a late callback printed
    "Audio saved to None" on stdout and could play audio through ``os.system('aplay')``
    with ALSA's messages on our stderr). The espeak-ng command is the same synthesizer,
    synchronous, in its own process (no process-wide engine, no lock), 10-30 ms a sentence.
    Where the program is absent, :class:`Pyttsx3Backend` works around those three problems.
    """

    language: str = "es"
    voice: str | None = None  # espeak-ng voice (file) name; None: found from the language
    rate: int | None = None  # words per minute; None: espeak-ng's default (175)

    def open(self) -> None:
        self._espeak = shutil.which("espeak-ng")
        if self._espeak is None:
            raise BackendUnavailable("espeak-ng is not installed (Debian package espeak-ng)")
        if self.voice is None:
            code = _language(self.language)
            listing = self._run([self._espeak, f"--voices={code}"], "list its voices").stdout
            self.voice = find_voice(listing.decode(errors="replace"), code)
            if self.voice is None:
                raise BackendUnavailable(f"espeak-ng has no voice for language {self.language!r}")

    def _run(self, command: list[str], what: str, data: bytes | None = None,
             timeout: float = 60) -> subprocess.CompletedProcess:
        try:
            done = subprocess.run(command, input=data, capture_output=True, timeout=timeout,
                                  check=False)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise BackendUnavailable(f"{Path(command[0]).name} cannot {what} ({exc})") from None
        if done.returncode != 0:
            reason = _last_line(done.stderr, f"exit status {done.returncode}")
            raise BackendUnavailable(f"{Path(command[0]).name} cannot {what} ({reason})")
        return done

    def _synth_command(self, text: str) -> list[str]:
        command = [self._espeak or "espeak-ng", "-v", self.voice or self.language]
        if self.rate is not None:
            command += ["-s", str(self.rate)]
        return command

    def close(self) -> None:
        pass


#: 50 ms of silence (16 kHz mono WAV) played when the speaker opens: a missing or broken
#: sound device is found before the first announcement, so its notice comes first.
def _silence_wav(seconds: float = 0.05, rate: int = 16000) -> bytes:
    out = io.BytesIO()
    with wave.open(out, "wb") as wav:
        wav.setnchannels(1)
        wav.setsampwidth(2)
        wav.setframerate(rate)
        wav.writeframes(b"\0\0" * int(rate * seconds))
    return out.getvalue()


class SpeakBackend(_EspeakBackend):
    """Speak aloud: espeak-ng synthesises the sentence (WAV on its stdout) and ``aplay``
    plays it on the default sound device (ALSA: a sound card, or PulseAudio through its
    ALSA plugin). ``open()`` first plays 50 ms of silence, so a missing device is reported
    before anything is announced. aplay's messages (ALSA's included) are captured, never
    printed; a failed playback raises :class:`BackendUnavailable` (the teller falls back
    to text). A render that returns normally was really played: aplay drains the audio
    before it exits 0."""

    plays = True

    def open(self) -> None:
        super().open()
        self._aplay = shutil.which("aplay")
        if self._aplay is None:
            raise BackendUnavailable("aplay is not installed (Debian package alsa-utils)")
        self._play(_silence_wav())

    def _play(self, wav: bytes) -> None:
        try:
            self._run([self._aplay, "-q", "-"], "play sound", data=wav)
        except BackendUnavailable as exc:
            raise BackendUnavailable(f"no sound output: {exc}") from None

    def render(self, text: str, seq: int, t: float, user: int) -> Path | None:
        wav = self._run([*self._synth_command(text), "--stdout", "--", text], "speak").stdout
        self._play(wav)
        return None


@dataclass
class WavBackend(_EspeakBackend):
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
        self._run([*self._synth_command(text), "-w", str(path), "--", text], "write a WAV")
        if not path.is_file():
            raise RuntimeError(f"espeak-ng wrote no WAV for {text!r}")
        return path


class Pyttsx3Backend:
    """pyttsx3, for machines without the espeak-ng program: its platform driver (SAPI5 on
    Windows, NSSpeechSynthesizer on macOS, libespeak-ng through ctypes elsewhere), one engine
    created in the teller's worker thread, one sentence per ``runAndWait``.

    Every sentence is written to a WAV (``save_to_file``); the backend then waits for the
    driver's ``finished-utterance`` and checks the file, because the espeak driver can return
    from ``runAndWait`` before the file is written when the machine is busy. Speaking
    (``directory`` None) plays that WAV itself, as :class:`SpeakBackend` does (aplay; afplay
    on macOS; winsound on Windows), never through the driver's ``os.system('aplay ...')``.
    The espeak driver prints "Audio saved to ..." from its synthesis callback: that would land
    among the headless JSON lines on stdout, and redirecting ``sys.stdout`` (process-wide)
    would swallow those lines as well, so the driver module's ``print`` is made a no-op.
    """

    def __init__(self, language: str = "es", voice: str | None = None, rate: int | None = None,
                 directory: Path | str | None = None, timeout: float = 30.0) -> None:
        self.language, self.voice, self.rate, self.timeout = language, voice, rate, timeout
        self.directory = None if directory is None else Path(directory)
        self.plays = self.directory is None
        self._engine: object = None
        self._done = threading.Event()

    def open(self) -> None:
        try:
            import pyttsx3  # type: ignore[import-untyped]
        except ImportError:
            raise BackendUnavailable("pyttsx3 is not installed (pip install pyttsx3)") from None
        try:
            engine = pyttsx3.init()
        except Exception as exc:  # each driver fails its own way (no libespeak, no SAPI)
            raise BackendUnavailable(f"pyttsx3 cannot start ({exc})") from None
        driver = sys.modules.get("pyttsx3.drivers.espeak")
        if driver is not None:
            driver.print = lambda *args, **kwargs: None  # type: ignore[attr-defined]
        engine.connect("finished-utterance", lambda name, completed: self._done.set())
        voice = self.voice or _pyttsx3_voice(engine, _language(self.language))
        if voice is None:
            raise BackendUnavailable(f"pyttsx3 has no voice for language {self.language!r}")
        engine.setProperty("voice", voice)
        if self.rate is not None:
            engine.setProperty("rate", self.rate)
        self._engine = engine
        if self.directory is not None:
            try:
                self.directory.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise BackendUnavailable(f"cannot write WAVs to {self.directory}: {exc}") from exc
        else:
            self._player = _wav_player()

    def render(self, text: str, seq: int, t: float, user: int) -> Path | None:
        import tempfile

        if self.directory is not None:
            path = self.directory / f"{seq:04d}_t{t:08.3f}_u{user}.wav"
        else:
            handle, name = tempfile.mkstemp(suffix=".wav", prefix="poseapp-say-")
            os.close(handle)
            path = Path(name)
        try:
            self._done.clear()
            engine: Any = self._engine
            engine.save_to_file(text, str(path))
            engine.runAndWait()
            if not self._done.wait(self.timeout):
                raise BackendUnavailable(f"pyttsx3 did not finish {text!r}")
            try:
                with wave.open(str(path)) as wav:
                    if wav.getnframes() == 0:
                        raise wave.Error("no audio")
            except (OSError, EOFError, wave.Error) as exc:
                raise BackendUnavailable(f"pyttsx3 wrote no usable WAV ({exc})") from None
            if self.directory is not None:
                return path
            self._player(path)
            return None
        finally:
            if self.directory is None:
                with contextlib.suppress(OSError):
                    path.unlink()

    def close(self) -> None:
        self._engine = None


def _pyttsx3_voice(engine: Any, code: str) -> str | None:
    """The id of a pyttsx3 voice for the language ``code`` ("es"), if there is one."""
    def langs(voice: Any) -> list[str]:
        out = []
        for item in getattr(voice, "languages", None) or []:
            if isinstance(item, bytes):
                item = item.decode(errors="ignore")
            out.append(str(item).lower().replace("_", "-").lstrip("\x05"))
        return out

    voices = list(engine.getProperty("voices") or [])
    for exact in (True, False):
        for voice in voices:
            ident = str(voice.id).lower()
            names = [*langs(voice), ident.rsplit("/", 1)[-1], ident.rsplit(".", 1)[-1]]
            if any(n == code if exact else n.startswith(code + "-") for n in names):
                return str(voice.id)
    return None


def _wav_player() -> Callable[[Path], None]:
    """A function that plays a WAV file to the end on this platform's default sound device."""
    if sys.platform == "win32":
        import winsound  # type: ignore[import-not-found]

        return lambda path: winsound.PlaySound(str(path), winsound.SND_FILENAME)
    program = shutil.which("afplay" if sys.platform == "darwin" else "aplay")
    if program is None:
        raise BackendUnavailable("no program to play sound (aplay: Debian package alsa-utils)")

    def play(path: Path) -> None:
        command = [program, str(path)] if sys.platform == "darwin" else [program, "-q", str(path)]
        try:
            done = subprocess.run(command, capture_output=True, timeout=60, check=False)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise BackendUnavailable(f"no sound output: {exc}") from None
        if done.returncode != 0:
            reason = _last_line(done.stderr, f"exit status {done.returncode}")
            raise BackendUnavailable(f"no sound output: {Path(program).name} ({reason})")

    return play


def make_backend(no_voice: bool = False, voice_out: Path | str | None = None,
                 language: str = "es", voice: str | None = None, rate: int | None = None,
                 engine: str | None = None):
    """The backend for the CLI flags ``--no-voice`` / ``--voice-out DIR`` (default: speak).

    ``engine``: "espeak-ng" (the program), "pyttsx3", or None: the espeak-ng program when it
    is installed, pyttsx3 otherwise (Windows, macOS)."""
    if no_voice:
        return PrintBackend()
    if engine is None:
        engine = "espeak-ng" if shutil.which("espeak-ng") else "pyttsx3"
    if engine == "pyttsx3":
        return Pyttsx3Backend(language=language, voice=voice, rate=rate, directory=voice_out)
    if voice_out is not None:
        return WavBackend(language=language, voice=voice, rate=rate, directory=Path(voice_out))
    return SpeakBackend(language=language, voice=voice, rate=rate)


# --- the teller ---------------------------------------------------------------------------


class Spoken(NamedTuple):
    """One rendered announcement: ``t`` and ``user`` of its pose event, what was said.

    ``played``: its audio went to a sound device and the playback ended (False for text
    and WAV files); ``started`` / ``ended``: ``time.monotonic()`` around the rendering.
    """

    t: float
    user: int
    text: str
    path: Path | None
    played: bool = False
    started: float = 0.0
    ended: float = 0.0
    label: str | None = None


def spoken_record(said: Spoken) -> dict:
    """The ``spoken`` record (``poseapp.records.Spoken``) of an announcement really played."""
    from poseapp import records

    return records.Spoken(t=round(said.t, 3), user=said.user, label=said.label,
                          sentence=said.text,
                          seconds=round(said.ended - said.started, 3)).to_json()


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
    ``on_notice(message)`` replaces writing the notice to ``notice_stream`` (a front end
    that prints JSON records makes it a record); ``on_spoken(Spoken)`` is called after each
    rendering. Both run in the worker thread, except a notice raised while the backend
    opens, which is delivered before the constructor returns (so it comes first).
    """

    def __init__(self, backend: Backend | None = None, language: str = "es",
                 several: bool = False, say_lost: bool = False,
                 echo: Callable[[str], None] | None = None,
                 notice_stream: TextIO | None = None, open_timeout: float = 10.0,
                 keep_all: bool = False, fallback_stream: TextIO | None = None,
                 phrases: dict[str, str] | None = None,
                 on_notice: Callable[[str], None] | None = None,
                 on_spoken: Callable[[Spoken], None] | None = None) -> None:
        self.language = _language(language)
        self.phrases = dict(phrases or {})  # label -> words, for labels outside the 18
        self.on_notice = on_notice
        self.on_spoken = on_spoken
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
    def played(self) -> list[Spoken]:
        """The announcements whose audio was really played on a sound device."""
        with self._cond:
            return [s for s in self.spoken if s.played]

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
        """Render everything pending (all WAVs written), then stop the worker thread.

        ``timeout``: seconds to wait without progress (a sentence finished resets it), so a
        long queue of sentences is said to the end but a hung device does not hang us.
        """
        with self._cond:
            self._closing = True
            self._cond.notify_all()
        while True:
            done = len(self.spoken)
            self._thread.join(timeout)
            if not self._thread.is_alive() or timeout is None or len(self.spoken) == done:
                return

    def __enter__(self) -> Teller:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # worker thread ------------------------------------------------------------------------

    def _fall_back(self, reason: str) -> None:
        self.notice = f"voice output unavailable, showing text instead: {reason}"
        if self.on_notice is not None:
            with contextlib.suppress(Exception):
                self.on_notice(self.notice)
        else:
            stream = self._notice_stream or sys.stderr
            stream.write(self.notice + "\n")
            stream.flush()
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
            path, played, started = None, False, time.monotonic()
            try:
                try:
                    path = self.backend.render(item.text, item.seq, item.t, item.user)
                    played = bool(getattr(self.backend, "plays", False))
                except BackendUnavailable as exc:  # e.g. no sound card: text from now on
                    self._fall_back(str(exc))
                    path = self.backend.render(item.text, item.seq, item.t, item.user)
                if self.echo is not None:
                    self.echo(item.text)
            except Exception as exc:
                self.errors.append(f"{type(exc).__name__}: {exc}")
            done = Spoken(item.t, item.user, item.text, path, played, started, time.monotonic(),
                          item.label)
            if self.on_spoken is not None:
                try:
                    self.on_spoken(done)
                except Exception as exc:
                    self.errors.append(f"{type(exc).__name__}: {exc}")
            with self._cond:
                self.spoken.append(done)
                self._busy = False
                self._cond.notify_all()
        with contextlib.suppress(Exception):
            self.backend.close()
