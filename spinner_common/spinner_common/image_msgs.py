"""sensor_msgs/Image and CompressedImage <-> numpy, without cv_bridge (which breaks under numpy 2).

Mono8 only, the lab camera's format. Shared by every node that publishes or
consumes frames (spinner_sim, spinner_tracker, the player).
"""

from __future__ import annotations

import cv2
import numpy as np
from sensor_msgs.msg import CompressedImage, Image

PNG_FORMAT = "mono8; png compressed "


def mono8_to_image(img: np.ndarray, header) -> Image:
    """A (H, W) uint8 array as a sensor_msgs/Image (encoding mono8, step = W)."""
    if img.dtype != np.uint8 or img.ndim != 2:
        raise ValueError(f"expected a (H, W) uint8 frame, got {img.dtype} {img.shape}")
    msg = Image(header=header, height=img.shape[0], width=img.shape[1], encoding="mono8", is_bigendian=0,
                step=img.shape[1])
    msg.data = np.ascontiguousarray(img).tobytes()
    return msg


def image_to_mono8(msg: Image) -> np.ndarray:
    """A sensor_msgs/Image (mono8 or 8UC1) as a (H, W) uint8 array; ValueError for anything else."""
    if msg.encoding not in ("mono8", "8UC1"):
        raise ValueError(f"unsupported image encoding {msg.encoding!r} (need mono8)")
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    buf = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    if step < w or buf.size < h * step:
        raise ValueError(f"image data holds {buf.size} bytes, need {h} rows x step {step} (width {w})")
    return buf[: h * step].reshape(h, step)[:, :w]


def mono8_to_png(img: np.ndarray, header) -> CompressedImage:
    """A (H, W) uint8 array as a lossless PNG sensor_msgs/CompressedImage."""
    ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:
        raise ValueError("PNG encoding failed")
    msg = CompressedImage(header=header, format=PNG_FORMAT)
    msg.data = buf.tobytes()
    return msg


def compressed_to_mono8(msg: CompressedImage) -> np.ndarray:
    """Decode a PNG/JPEG sensor_msgs/CompressedImage to (H, W) uint8; ValueError if corrupt."""
    img = cv2.imdecode(np.frombuffer(bytes(msg.data), dtype=np.uint8), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise ValueError(f"compressed frame ({msg.format!r}, {len(msg.data)} bytes) could not be decoded")
    return img
