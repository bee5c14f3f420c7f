"""One home for the defaults several stages share (seconds, metres, frames per second)."""

from __future__ import annotations

#: Seconds after the end of a label utterance before its frames count (the thesis's rule).
SETTLE_SECONDS = 0.5

#: The usual skeleton frame rate (OpenNI / Kinect), frames per second.
FRAME_RATE = 30.0

#: Seconds of trailing silence after which Vosk ends an utterance, for Kaldi's endpoint
#: rules 2, 3 and 4 (confident end, fairly confident, always). Vosk's models ship
#: 0.5 / 1.0 / 2.0. Measured on the Korean test session (bench/asr_latency.py, BENCHMARKS.md):
#: end of speech -> final result 1.07 s median with the model's rules, 0.74 s with these,
#: 30 of 30 commands right. 0.1 / 0.6 / 1.1 gives 0.68 s but cuts more commands in two, and
#: the cut pieces are misheard more often (48 vs 58 of 60 right with 1 s between commands);
#: below about 0.6 s Vosk's own decoding lag dominates. Early commit (below) does the rest.
ENDPOINT_DELAYS = (0.2, 0.7, 1.2)

#: Early commit: seconds of audio the recognizer's partial result must stay unchanged before
#: the labeler may take a complete command from it, ahead of the endpointer (None: off).
#: The final result then confirms or corrects it; the dataset uses the final's word times.
EARLY_COMMIT_SECONDS: float | None = 0.2

#: Seconds added to the last endpoint delay to make the join window (word edges' margin).
JOIN_MARGIN_SECONDS = 0.3


def join_window_for(rule4: float) -> float:
    """The join window that goes with endpoint rule 4's delay ``rule4`` (seconds).

    A pause shorter than rule 4's delay may or may not split an utterance (that depends on
    how sure the decoder is that a phrase ended); one longer always does. Fragments at most
    ``rule4`` plus a margin apart are joined, so a command with a pause in it reads the same
    whichever way Vosk cut it.
    """
    return round(rule4 + JOIN_MARGIN_SECONDS, 6)


#: Seconds: speech fragments whose gap is at most this form one command (see above).
JOIN_WINDOW_SECONDS = join_window_for(ENDPOINT_DELAYS[2])

#: The user area in front of the sensor, metres: x from..to (sideways), z from..to (away).
USER_AREA_X = (-0.9, 0.9)
USER_AREA_Z = (1.4, 3.8)
