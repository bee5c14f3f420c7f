"""One home for the defaults several stages share (seconds, metres, frames per second)."""

from __future__ import annotations

#: Seconds after the end of a label utterance before its frames count (the thesis's rule).
SETTLE_SECONDS = 0.5

#: The usual skeleton frame rate (OpenNI / Kinect), frames per second.
FRAME_RATE = 30.0

#: Seconds of trailing silence after which Vosk ends an utterance, for Kaldi's endpoint
#: rules 2, 3 and 4 (confident end, fairly confident, always). Vosk's models ship
#: 0.5 / 1.0 / 2.0; these are shorter: end of speech -> label event 1.07 s -> 0.74 s median
#: (commands with a position 0.99 -> 0.68 s), the ten Korean test commands still all right
#: (bench/asr_latency.py, BENCHMARKS.md).
ENDPOINT_DELAYS = (0.2, 0.7, 1.2)

#: Seconds: speech fragments whose gap is at most this form one command. A pause longer
#: than the last endpoint delay always splits an utterance, so fragments of one command
#: are at most about that far apart, plus the margin of a word's edges.
JOIN_WINDOW_SECONDS = ENDPOINT_DELAYS[2] + 0.3

#: The user area in front of the sensor, metres: x from..to (sideways), z from..to (away).
USER_AREA_X = (-0.9, 0.9)
USER_AREA_Z = (1.4, 3.8)
