"""Camera path speed: MediaPipe pose frames/s on one core, and newest-wins against a queue.

    python bench/camera.py                 # the real 205-picture video beside the checkout
    python bench/camera.py --video FILE --core 1 --repeat 2

Pinned to one core (``sched_setaffinity`` before MediaPipe starts its threads, OpenCV at one
thread). Measures, on the same decoded pictures:

- decoding alone (OpenCV), estimation alone at the video's size and at half of it, the whole
  ``VideoSource`` path (decode + estimate + 33->15 conversion with the estimated joint
  orientations), and the alternative ``static_image_mode=True`` (the person detector on
  every picture instead of tracking);
- the conversion's own cost: positions only against positions plus orientations (the head's
  yaw from the face landmarks, the bones' rotations), microseconds per frame;
- a live camera stood in for by the video played at PACE pictures/s through ``CameraSource``
  (newest picture wins, the others dropped) against a first-in-first-out queue of the same
  pictures (each decoded as it arrives, all estimated in order): frames delivered per
  second, pictures dropped, and the latency from a picture's arrival to its frame;
- at a webcam's 30 pictures/s, the latency from a picture's arrival to its frame, to its
  classification by a RecognizeSession and to the pose events it announces.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED_VIDEO = ROOT.parent / "shared" / "data" / "media" / "video.avi"
TEST_VIDEO = ROOT / "tests" / "data" / "media" / "street-60.mp4"


def pin(core: int) -> None:
    os.sched_setaffinity(0, {core})
    import cv2

    cv2.setNumThreads(1)


def decode(path: Path, limit: int | None = None) -> tuple[list, float, float]:
    """(pictures, CPU seconds to decode them, the file's frame rate)."""
    import cv2

    cap = cv2.VideoCapture(str(path))
    rate = cap.get(cv2.CAP_PROP_FPS) or 30.0
    pictures = []
    start = time.process_time()
    while limit is None or len(pictures) < limit:
        ok, image = cap.read()
        if not ok:
            break
        pictures.append(image)
    seconds = time.process_time() - start
    cap.release()
    return pictures, seconds, rate


def estimate_all(pictures: list, still: bool = False) -> tuple[list[float], list[float], int]:
    """(wall seconds per picture, CPU seconds per picture, pictures with a person).

    CPU time is the whole process's (MediaPipe's own threads included), all on one core.
    """
    from poseapp.sources.camera import PoseEstimator, to_skeleton

    times, cpu = [], []
    found = 0
    with PoseEstimator(still=still) as estimator:
        for image in pictures:
            start, start_cpu = time.perf_counter(), time.process_time()
            marks = estimator.estimate(image)
            if marks is not None:
                to_skeleton(marks)
                found += 1
            times.append(time.perf_counter() - start)
            cpu.append(time.process_time() - start_cpu)
    return times, cpu, found


def conversion_cost(pictures: list, passes: int = 20) -> dict:
    """CPU microseconds per frame of the 33 -> 15 conversion, positions only (``to_joints``,
    the camera path before it estimated orientations) against positions, orientations and
    the head's yaw (``to_skeleton``), on the landmarks of the same pictures, in one run."""
    from poseapp.sources.camera import PoseEstimator, to_joints, to_skeleton

    with PoseEstimator(still=False) as estimator:
        marks = [m for m in map(estimator.estimate, pictures) if m is not None]
    result = {"frames": len(marks)}
    for name, convert in (("positions_only_us", to_joints),
                          ("with_orientations_us", to_skeleton)):
        start = time.process_time()
        for _ in range(passes):
            for m in marks:
                convert(m)
        result[name] = round(1e6 * (time.process_time() - start) / (passes * len(marks)), 1)
    result["orientations_cost_us"] = round(result["with_orientations_us"]
                                           - result["positions_only_us"], 1)
    return result


def summary(times: list[float], cpu: list[float], found: int, n: int) -> dict:
    return {
        "wall_median_ms": round(1000 * statistics.median(times), 1),
        "wall_p95_ms": round(1000 * sorted(times)[int(0.95 * (len(times) - 1))], 1),
        "wall_frames_per_s": round(len(times) / sum(times), 1),
        "cpu_median_ms": round(1000 * statistics.median(cpu), 1),
        "frames_per_cpu_s": round(len(cpu) / sum(cpu), 1),
        "found": f"{found}/{n}",
    }


def video_source(path: Path) -> dict:
    from poseapp.sources.camera import VideoSource

    start, start_cpu = time.perf_counter(), time.process_time()
    source = VideoSource(path)
    frames = list(source)
    seconds, cpu = time.perf_counter() - start, time.process_time() - start_cpu
    return {"frames": len(frames), "found": source.stats.found,
            "wall_frames_per_s": round(len(frames) / seconds, 1),
            "frames_per_cpu_s": round(len(frames) / cpu, 1)}


def newest_wins(path: Path, pace: float) -> dict:
    """The video as a live camera at ``pace`` pictures/s through CameraSource."""
    from poseapp.clock import SessionClock
    from poseapp.sources.camera import CameraSource

    clock = SessionClock()
    source = CameraSource(str(path), pace=pace, clock=clock)
    latencies = []
    start = clock.now()
    count = 0
    for frame in source:
        latencies.append(clock.now() - frame.t)
        count += 1
    seconds = clock.now() - start
    source.close()
    stats = source.stats
    return {
        "pictures": stats.received, "frames": count, "dropped": stats.dropped,
        "frames_per_s": round(count / seconds, 1),
        "latency_median_ms": round(1000 * statistics.median(latencies), 1),
        "latency_max_ms": round(1000 * max(latencies), 1),
    }


def to_pose_events(path: Path, pace: float) -> dict:
    """Arrival of a picture -> its frame -> the RecognizeSession's pose event, on one clock."""
    from poseapp.clock import SessionClock
    from poseapp.learning.tree import PoseModel
    from poseapp.session.recognize import RecognizeSession
    from poseapp.sim.people import Person
    from poseapp.sim.recordings import simulate_batch
    from poseapp.sources.camera import CameraSource

    labels = ["STAND_TURNED_LEFT", "STAND_TURNED_FORWARD", "SIT_LOOKING_RIGHT"]
    model = PoseModel(feature_set="body", ccp_alpha=0.0).fit(
        simulate_batch([Person(1.72, seed=1)], labels, seconds_per_pose=4, seed=1))
    session = RecognizeSession(model)
    clock = SessionClock()
    source = CameraSource(str(path), pace=pace, clock=clock)
    to_frame, to_session, to_event = [], [], []
    for frame in source:
        got = clock.now()
        events = session.on_frame(frame)
        done = clock.now()
        to_frame.append(got - frame.t)
        to_session.append(done - frame.t)
        if events:
            to_event.append(done - frame.t)
    source.close()

    def ms(values: list[float]) -> str:
        """median / max, milliseconds."""
        if not values:
            return "-"
        return f"{1000 * statistics.median(values):.1f} / {1000 * max(values):.1f}"

    return {
        "frames": len(to_frame), "dropped": source.stats.dropped, "pose_events": len(to_event),
        "arrival_to_frame_median_max_ms": ms(to_frame),
        "arrival_to_classified_median_max_ms": ms(to_session),
        "arrival_to_pose_event_median_max_ms": ms(to_event),
    }


def queued(path: Path, pace: float) -> dict:
    """The alternative: every picture decoded, queued and estimated in order (none dropped)."""
    import cv2

    from poseapp.sources.camera import PoseEstimator

    latencies = []
    cap = cv2.VideoCapture(str(path))
    with PoseEstimator(still=False) as estimator:
        origin = time.perf_counter()
        i = 0
        while True:
            arrival = origin + i / pace
            delay = arrival - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            ok, image = cap.read()
            if not ok:
                break
            estimator.estimate(image)
            latencies.append(time.perf_counter() - arrival)
            i += 1
        seconds = time.perf_counter() - origin
    cap.release()
    return {
        "pictures": i, "frames": i, "dropped": 0,
        "frames_per_s": round(i / seconds, 1),
        "latency_median_ms": round(1000 * statistics.median(latencies), 1),
        "latency_max_ms": round(1000 * max(latencies), 1),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--video", type=Path, help="default: shared/data/media/video.avi, "
                        "else tests/data/media/street-60.mp4")
    parser.add_argument("--core", type=int, default=0, help="the CPU core to run on (0)")
    parser.add_argument("--repeat", type=int, default=1, help="passes over the pictures (1)")
    parser.add_argument("--pace", type=float, default=None,
                        help="live camera stand-in, pictures/s (default: the video's rate)")
    parser.add_argument("--json", action="store_true", help="print JSON only")
    args = parser.parse_args()
    path = args.video or (SHARED_VIDEO if SHARED_VIDEO.is_file() else TEST_VIDEO)
    pin(args.core)
    import cv2

    pictures, decode_s, rate = decode(path)
    pictures = pictures * args.repeat
    height, width = pictures[0].shape[:2]
    half = [cv2.resize(p, (width // 2, height // 2), interpolation=cv2.INTER_AREA)
            for p in pictures]
    n = len(pictures)
    pace = args.pace or rate
    results = {
        "video": str(path), "pictures": n, "size": f"{width}x{height}", "core": args.core,
        "load_1min": round(os.getloadavg()[0], 2),
        "decode_frames_per_cpu_s": round(n / args.repeat / decode_s, 1),
        "estimate_full_size": summary(*estimate_all(pictures), n),
        "estimate_half_size": summary(*estimate_all(half), n),
        "estimate_static_mode (alternative)": summary(*estimate_all(pictures, still=True), n),
        "video_source_path": video_source(path),
        "conversion_33_to_15_cpu": conversion_cost(pictures[:n // args.repeat]),
        f"live_newest_wins_at_{pace:g}_per_s": newest_wins(path, pace),
        f"live_fifo_queue_at_{pace:g}_per_s (alternative)": queued(path, pace),
        "webcam_30_per_s_to_pose_events": to_pose_events(path, 30.0),
    }
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        for key, value in results.items():
            print(f"{key}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
