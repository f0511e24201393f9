"""The size limits of every input (messages, images, teach-mode paths), in one place.

Each limit is checked before the input is decoded or memory is allocated for it, and a broken
limit is an InputError that names the input, its size and the limit. The limits are documented
in ``docs/messages.md`` (generated: :func:`limits_table`). They are generous for a cell (a
5-minute trajectory at 500 Hz, a 25-megapixel image) and far below what exhausts a machine (a
10-million-point trajectory is 794 MB of JSON; a 1.2 MB PNG can decode to 20000x20000 pixels).
"""

from __future__ import annotations

from tplfd.errors import InputError

MiB = 1 << 20

MAX_PATH_POINTS = 100_000          # a path (t, x, y, z, g): 33 min at 50 Hz, 200 s at 500 Hz
MAX_TRAJECTORY_POINTS = 150_000    # a joint trajectory: 5 min at the control rate of 500 Hz
MAX_FEATURES = 50_000              # keypoints of one image (the detectors keep 3000 by default)
MAX_HANDS = 100                    # hand boxes of one image
MAX_FRAMES = 1_000                 # frames (task parameters) in one image
MAX_INDICES = 1_000                # demonstrations named in one train request
MAX_PATH_FILE_BYTES = 64 * MiB     # a path CSV file (100,000 rows of 5 numbers are ~5 MB)

MAX_IMAGE_SIDE = 10_000            # pixels, width or height
MAX_IMAGE_PIXELS = 25_000_000      # width x height (a 6000x4000 sensor is 24 MP)
MAX_IMAGE_BYTES = 64 * MiB         # one encoded image (PNG / JPEG)

MAX_TEACH_RATE = 500.0             # Hz, the control rate: a path sampled faster says nothing more
MAX_TEACH_SPEED = 1.0              # m/s of the tool between way points (the UR5's tool limit)
MAX_TEACH_PAUSE = 60.0             # s at a repeated way point

MAX_SMALL_MESSAGE_BYTES = 1 * MiB  # any message without arrays of points or images
MAX_LARGE_MESSAGE_BYTES = 128 * MiB  # a message that may carry an image, a model or a trajectory
# Zenoh drops (at the router already) any message larger than this, before any process allocates
# it; under it a message over its type's limit is refused with the reason on the error key
ZENOH_MAX_MESSAGE_BYTES = 2 * MAX_LARGE_MESSAGE_BYTES


def check_count(what: str, count: int, limit: int, unit: str) -> None:
    """InputError unless ``count`` <= ``limit``: '<what> has <count> <unit>, over the limit of ...'."""
    if count > limit:
        raise InputError(f"{what} has {count:,} {unit}, over the limit of {limit:,} {unit} "
                         "(docs/messages.md, Limits)")


def check_range(what: str, value: float, high: float, unit: str) -> None:
    """InputError unless ``value`` is a finite number in (0, ``high``]."""
    if not (isinstance(value, (int, float)) and 0 < value <= high):
        raise InputError(f"{what} must be a number in (0, {high:g}] {unit}, got {value!r}")


def check_image_size(what: str, width: int, height: int) -> None:
    """InputError unless a ``width`` x ``height`` image is within the image limits."""
    if width <= 0 or height <= 0:
        raise InputError(f"{what}: image size {width}x{height} is not positive")
    if max(width, height) > MAX_IMAGE_SIDE or width * height > MAX_IMAGE_PIXELS:
        raise InputError(f"{what}: an image of {width}x{height} pixels is over the limit of "
                         f"{MAX_IMAGE_SIDE} pixels a side and {MAX_IMAGE_PIXELS:,} pixels "
                         "(docs/messages.md, Limits)")


def limits_table() -> list[tuple[str, str]]:
    """(what, limit) rows of every limit, for docs/messages.md."""
    return [
        ("any message without points or images (its JSON bytes)", f"{MAX_SMALL_MESSAGE_BYTES // MiB} MiB"),
        ("any message that may carry points, an image, features or a model (its JSON bytes; "
         "each message's section below says its own)", f"{MAX_LARGE_MESSAGE_BYTES // MiB} MiB"),
        ("any Zenoh message (dropped by Zenoh itself, at the router: "
         "`transport/link/rx/max_message_size`)", f"{ZENOH_MAX_MESSAGE_BYTES // MiB} MiB"),
        ("points of a path (Demonstration.path, Path.points, a teach-mode path, a demo CSV)",
         f"{MAX_PATH_POINTS:,}"),
        ("bytes of a path CSV file", f"{MAX_PATH_FILE_BYTES // MiB} MiB"),
        ("samples of a Trajectory (5 min at 500 Hz)", f"{MAX_TRAJECTORY_POINTS:,}"),
        ("features of one ImageFeatures", f"{MAX_FEATURES:,}"),
        ("hands of one ImageFeatures", f"{MAX_HANDS:,}"),
        ("frames of LocaliseReply, PlanReply", f"{MAX_FRAMES:,}"),
        ("indices of a TrainRequest", f"{MAX_INDICES:,}"),
        ("encoded image bytes (camera/image, inline images, image files)", f"{MAX_IMAGE_BYTES // MiB} MiB"),
        ("image size, read from the PNG/JPEG header before decoding",
         f"{MAX_IMAGE_SIDE:,} pixels a side, {MAX_IMAGE_PIXELS:,} pixels"),
        ("TeachCommand.rate", f"(0, {MAX_TEACH_RATE:g}] Hz"),
        ("TeachCommand.speed", f"(0, {MAX_TEACH_SPEED:g}] m/s"),
        ("TeachCommand.pause", f"(0, {MAX_TEACH_PAUSE:g}] s"),
    ]
