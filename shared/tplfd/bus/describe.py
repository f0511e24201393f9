"""One-line, human-readable descriptions of bus samples (``tplfd echo``, ``tplfd list``).

JSON messages are printed as their JSON with large arrays summarised (an NDArray becomes
``<float32 (812, 128)>``, a long list ``<list of 300>``); images as their encoding, size and metadata.
"""

from __future__ import annotations

import json
from typing import Any

from tplfd.bus import messages
from tplfd.bus.session import RawSample, image_sample
from tplfd.errors import InputError

MAX_LIST = 8


def describe(sample: RawSample) -> str:
    """``<key> <what>``: the decoded message, an image summary, or the raw bytes' start."""
    mime = sample.encoding.split(";")[0]
    if mime in messages.IMAGE_ENCODINGS:
        try:
            meta, image = image_sample(sample)
        except InputError as error:
            return f"{sample.key} {mime} {len(sample.payload)} bytes, bad metadata: {error}"
        return (f"{sample.key} {mime} {len(image)} bytes image_id={meta.image_id} "
                f"{meta.width}x{meta.height} stamp={meta.stamp}")
    if mime == messages.JSON_ENCODING:
        try:
            messages.decode(sample.payload)
            return f"{sample.key} {json.dumps(_summarise(json.loads(sample.payload)))}"
        except (InputError, ValueError) as error:
            return f"{sample.key} invalid message ({error}): {sample.summary()}"
    return f"{sample.key} {sample.encoding} {len(sample.payload)} bytes: {sample.summary(60)!r}"


def _summarise(value: Any) -> Any:
    """``value`` with NDArrays and long lists replaced by short descriptions."""
    if isinstance(value, dict):
        if set(value) == {"dtype", "shape", "data"}:
            return f"<{value['dtype']} {tuple(value['shape'])}>"
        return {key: _summarise(item) for key, item in value.items()}
    if isinstance(value, list):
        if len(value) > MAX_LIST:
            return f"<list of {len(value)}>"
        return [_summarise(item) for item in value]
    return value
