"""Session scripts: a whole scripted session (what people do, what they say, when) in a few lines.

From one script the project renders the skeleton frames (simulator), the timed transcript,
and the audio (espeak-ng), so a complete teaching or recognition session is reproducible.

Format (``#`` starts a comment; blank lines are ignored)::

    poseapp-script 1
    grammar es                         # es | en | ko | path to an .abnf file
    voice es                           # espeak-ng voice for rendered audio (default: grammar language)
    seed 7
    rate 30                            # frames per second
    person 1 height=1.70 arm=right     # a simulated person; more options: seed=N
    person 2 height=1.58 arm=left enter=12 leave=20
    0.0   pose STAND_TURNED_FORWARD    # TIME VERB ARGS [user=N]; the first person by default
    0.0   place 0.0 2.6                # stand at x, z (metres, camera frame)
    1.0   say "de pie y girado al frente"
    6.0   say cambio
    6.2   pose STAND_TURNED_LEFT
    6.2   wander on                    # walk around the user area (off: stay in place)
    7.5   say "girado a la izquierda"
    14.0  say para
    15.0  end

Verbs: ``pose LABEL``, ``place X Z``, ``wander on|off``, ``say TEXT``, ``lose SECONDS``
(tracking lost for that long), ``end`` (the session's last moment).
"""

from __future__ import annotations

import shlex
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from poseapp.defaults import FRAME_RATE
from poseapp.errors import InputError
from poseapp.events import ALL_LABELS, Utterance

SCRIPT_MAGIC = "poseapp-script"
SCRIPT_VERSION = 1
VERBS = ("pose", "place", "wander", "say", "lose", "end")

#: Rough speaking time per word, used for transcripts when no audio is rendered.
SECONDS_PER_WORD = 0.38
MIN_UTTERANCE_SECONDS = 0.45


class ScriptError(InputError):
    """A malformed script: the message names the line."""


@dataclass(frozen=True, slots=True)
class ScriptPerson:
    user: int
    height: float = 1.70
    arm: str = "right"
    seed: int | None = None
    enter: float = 0.0
    leave: float | None = None


@dataclass(frozen=True, slots=True)
class ScriptStep:
    t: float
    verb: str
    args: tuple[str, ...]
    user: int
    line: int


@dataclass(slots=True)
class SessionScript:
    """A parsed script: header settings, people and time-ordered steps."""

    grammar: str = "es"
    voice: str | None = None
    seed: int = 0
    rate: float = FRAME_RATE
    people: dict[int, ScriptPerson] = field(default_factory=dict)
    steps: list[ScriptStep] = field(default_factory=list)
    source: str = "<script>"

    @property
    def duration(self) -> float:
        ends = [s.t for s in self.steps if s.verb == "end"]
        if ends:
            return ends[0]
        return max((s.t for s in self.steps), default=0.0) + 2.0

    @property
    def says(self) -> list[ScriptStep]:
        return [s for s in self.steps if s.verb == "say"]

    @property
    def taught_labels(self) -> list[str]:
        """Pose labels the script puts people in, in order of first appearance."""
        seen: dict[str, None] = {}
        for s in self.steps:
            if s.verb == "pose":
                seen.setdefault(s.args[0], None)
        return list(seen)

    def transcript(self) -> list[Utterance]:
        """Estimated utterance times for each ``say`` (no audio needed)."""
        out = []
        for s in self.says:
            text = s.args[0]
            seconds = max(MIN_UTTERANCE_SECONDS, SECONDS_PER_WORD * len(text.split()))
            out.append(Utterance(start=s.t, end=round(s.t + seconds, 3), text=text))
        return out


def parse_script(text: str, source: str = "<script>") -> SessionScript:
    """Parse script text; raise ScriptError naming the line for anything malformed."""
    script = SessionScript(source=source)
    saw_magic = False
    for number, raw in enumerate(text.splitlines(), start=1):
        try:
            words = shlex.split(raw, comments=True)
        except ValueError as exc:
            raise ScriptError(f"{source}:{number}: {exc}") from None
        if not words:
            continue
        where = f"{source}:{number}"
        head, rest = words[0], words[1:]
        if not saw_magic:
            if head != SCRIPT_MAGIC or rest != [str(SCRIPT_VERSION)]:
                raise ScriptError(
                    f"{where}: a session script starts with '{SCRIPT_MAGIC} {SCRIPT_VERSION}'"
                )
            saw_magic = True
            continue
        if head in ("grammar", "voice", "seed", "rate"):
            if len(rest) != 1:
                raise ScriptError(f"{where}: '{head}' takes one value")
            _set_header(script, head, rest[0], where)
        elif head == "person":
            person = _parse_person(rest, where)
            if person.user in script.people:
                raise ScriptError(f"{where}: person {person.user} is declared twice")
            script.people[person.user] = person
        else:
            script.steps.append(_parse_step(head, rest, number, where, script))
    if not saw_magic:
        raise ScriptError(f"{source}: empty script")
    if not script.people:
        script.people[1] = ScriptPerson(user=1)
    for step in script.steps:
        if step.user not in script.people:
            raise ScriptError(f"{source}:{step.line}: no person {step.user} declared")
    script.steps.sort(key=lambda s: (s.t, s.line))
    return script


def load_script(path: str | Path) -> SessionScript:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScriptError(f"cannot read script {path}: {exc.strerror}") from None
    return parse_script(text, source=str(path))


def _set_header(script: SessionScript, key: str, value: str, where: str) -> None:
    try:
        if key == "grammar":
            script.grammar = value
        elif key == "voice":
            script.voice = value
        elif key == "seed":
            script.seed = int(value)
        else:
            script.rate = float(value)
            if not 1.0 <= script.rate <= 120.0:
                raise ValueError
    except ValueError:
        raise ScriptError(f"{where}: bad value for '{key}': {value!r}") from None


def _parse_person(words: list[str], where: str) -> ScriptPerson:
    if not words or not words[0].isdigit():
        raise ScriptError(f"{where}: 'person' needs a user number, e.g. 'person 1 height=1.70'")
    fields: dict[str, object] = {"user": int(words[0])}
    for item in words[1:]:
        key, sep, value = item.partition("=")
        if not sep:
            raise ScriptError(f"{where}: expected key=value, got {item!r}")
        try:
            if key in ("height", "enter") or key == "leave":
                fields[key] = float(value)
            elif key == "seed":
                fields[key] = int(value)
            elif key == "arm":
                if value not in ("left", "right"):
                    raise ValueError
                fields[key] = value
            else:
                raise ScriptError(f"{where}: unknown person option {key!r}")
        except ValueError:
            raise ScriptError(f"{where}: bad value for {key}: {value!r}") from None
    height = fields.get("height", 1.70)
    if not 1.0 <= float(height) <= 2.3:  # type: ignore[arg-type]
        raise ScriptError(f"{where}: height {height} m is not a person's height")
    return ScriptPerson(**fields)  # type: ignore[arg-type]


def _parse_step(
    head: str, words: list[str], number: int, where: str, script: SessionScript
) -> ScriptStep:
    try:
        t = float(head)
    except ValueError:
        raise ScriptError(
            f"{where}: expected a header (grammar, voice, seed, rate, person) or 'TIME VERB ...'"
        ) from None
    if t < 0:
        raise ScriptError(f"{where}: time {t} is negative")
    if not words:
        raise ScriptError(f"{where}: a verb is missing after the time")
    verb, args = words[0], words[1:]
    user = min(script.people) if script.people else 1
    if args and args[-1].startswith("user="):
        try:
            user = int(args[-1][5:])
        except ValueError:
            raise ScriptError(f"{where}: bad user: {args[-1]!r}") from None
        args = args[:-1]
    if verb not in VERBS:
        raise ScriptError(f"{where}: unknown verb {verb!r} (one of {', '.join(VERBS)})")
    expected = {"pose": 1, "place": 2, "wander": 1, "say": None, "lose": 1, "end": 0}[verb]
    if verb == "say":
        if not args:
            raise ScriptError(f"{where}: 'say' needs the words")
        args = [" ".join(args)]
    elif len(args) != expected:
        raise ScriptError(f"{where}: '{verb}' takes {expected} argument(s), got {len(args)}")
    if verb == "pose" and args[0] not in ALL_LABELS:
        raise ScriptError(f"{where}: unknown pose {args[0]!r}")
    if verb == "wander" and args[0] not in ("on", "off"):
        raise ScriptError(f"{where}: 'wander' takes on or off")
    if verb in ("place", "lose"):
        try:
            [float(a) for a in args]
        except ValueError:
            raise ScriptError(f"{where}: '{verb}' takes numbers") from None
    return ScriptStep(t=t, verb=verb, args=tuple(args), user=user, line=number)


def iter_script_frames(script: SessionScript) -> Iterator:
    """Render the script's people as skeleton frames in time order (the simulator does the body).

    Frames carry the label of the pose the person is holding, or None while moving
    between poses, so a rendered file is also the ground truth for tests. A ``place`` at
    time 0 puts the person there (a ``pose`` at time 0 is taken from the start); later ones
    make the person walk there. While wandering,
    a person walks to a new random spot of the user area whenever they arrive (not while
    sitting).
    """
    import numpy as np

    from poseapp.sim.people import Person
    from poseapp.sim.simulator import BodySimulator

    rng = np.random.default_rng(script.seed)
    start_places = {
        s.user: (float(s.args[0]), float(s.args[1]))
        for s in script.steps
        if s.verb == "place" and s.t <= 0.0
    }
    start_poses = {s.user: s.args[0] for s in script.steps if s.verb == "pose" and s.t <= 0.0}
    sims: dict[int, BodySimulator] = {}
    for user, spec in script.people.items():
        seed = spec.seed if spec.seed is not None else int(rng.integers(1 << 31))
        person = Person(height=spec.height, pointing_arm=spec.arm, seed=seed)
        sims[user] = BodySimulator(
            person,
            seed=int(rng.integers(1 << 31)),
            rate=script.rate,
            user=user,
            position=start_places.get(user),
            pose=start_poses.get(user, "STAND_TURNED_FORWARD"),
        )
    steps = [s for s in script.steps if not (s.verb in ("place", "pose") and s.t <= 0.0)]
    wandering: dict[int, bool] = dict.fromkeys(sims, False)
    walk_until: dict[int, float] = dict.fromkeys(sims, 0.0)
    lost_until: dict[int, float] = {}
    n_frames = int(round(script.duration * script.rate))
    step_frames = [int(np.ceil(s.t * script.rate - 1e-9)) for s in steps]
    next_step = 0
    i = 0
    while i < n_frames:
        t = i / script.rate
        while next_step < len(steps) and step_frames[next_step] <= i:
            step = steps[next_step]
            next_step += 1
            sim = sims[step.user]
            if step.verb == "pose":
                sim.set_pose(step.args[0])
            elif step.verb == "place":
                sim.set_target_position(float(step.args[0]), float(step.args[1]))
            elif step.verb == "wander":
                wandering[step.user] = step.args[0] == "on"
            elif step.verb == "lose":
                lost_until[step.user] = t + float(step.args[0])
        for user, sim in sims.items():
            if wandering[user] and t >= walk_until[user] and not sim.pose.startswith("SIT"):
                target = np.array(sim.set_target_position(*sim.area.sample(rng)))
                here = np.array(sim.current_position())
                walk = float(np.hypot(*(target - here))) / float(sim.person.walk_speed or 0.8)
                walk_until[user] = t + walk + float(rng.uniform(0.5, 2.0))
        # Run every body up to the next thing that happens, vectorised, then interleave users.
        boundaries = [n_frames]
        if next_step < len(steps):
            boundaries.append(step_frames[next_step])
        boundaries += [
            int(np.ceil(walk_until[u] * script.rate)) for u in sims if wandering[u]
        ]
        end = max(i + 1, min(boundaries))
        batches = {user: sim.run(end - i) for user, sim in sims.items()}
        for k in range(end - i):
            t = (i + k) / script.rate
            for user, batch in batches.items():
                spec = script.people[user]
                if t < spec.enter or (spec.leave is not None and t >= spec.leave):
                    continue
                frame = batch.frame(k)
                if t < lost_until.get(user, -1.0):
                    frame.conf = np.zeros_like(frame.conf)
                    frame.label = None
                yield frame
        i = end
