"""A video file from frames drawn one at a time: MP4 (H.264, imageio-ffmpeg's ffmpeg, streamed)
or GIF (pillow, one palette). `mjchain.render` draws the frames; this writes them."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["GIF_COLORS", "GIF_PALETTE_FRAMES", "encode_frames", "gif_delay"]

GIF_COLORS = 64  # one palette for the whole GIF (a following camera moves every pixel)
GIF_PALETTE_FRAMES = 16  # the frames the palette is taken from, evenly spaced


def gif_delay(fps: float) -> int:
    """A GIF frame's delay, ms: the format counts 10 ms units, and viewers slow delays under
    20 ms down, so ``fps`` is approximated (15 → 70 ms, 14.3 frames/s)."""
    return 10 * max(2, math.floor(100.0 / fps + 0.5))


def encode_frames(path: Path, frame, n: int, fps: float) -> None:
    """Write frames ``frame(0)`` … ``frame(n - 1)`` (each (h, w, 3) uint8), drawn one at a time:
    MP4 (imageio-ffmpeg, streamed) or GIF (pillow: one palette without dithering, taken from a
    few frames first; the frames are then held quantized, one byte per pixel)."""
    if path.suffix.lower() == ".gif":
        from PIL import Image

        picks = range(0, n, max(1, math.ceil(n / GIF_PALETTE_FRAMES)))
        sample = {i: frame(i) for i in picks}
        # one max-coverage palette: a third of pillow's per-frame adaptive palettes' bytes
        # (measured: 0.96 MB against 3.0 MB for 50 frames at 480x360) and no flicker
        palette = Image.fromarray(np.concatenate(list(sample.values()), axis=0)).quantize(
            colors=GIF_COLORS, method=Image.Quantize.MAXCOVERAGE, dither=Image.Dither.NONE
        )
        images = []
        for i in range(n):
            f = sample.pop(i) if i in sample else frame(i)
            images.append(Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE))
        images[0].save(
            path,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=gif_delay(fps),
            loop=0,
        )
        return
    import imageio.v2 as imageio

    with imageio.get_writer(
        path,
        format="FFMPEG",
        fps=fps,
        codec="libx264",
        pixelformat="yuv420p",
        quality=7,
        macro_block_size=1,  # sizes are even: no rescaling
        ffmpeg_log_level="error",
    ) as writer:
        for i in range(n):
            writer.append_data(frame(i))
