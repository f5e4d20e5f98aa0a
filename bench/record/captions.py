"""Captions burned into frames with Pillow (one dark strip across the top) and the frame grid of
a buffer's stages.  Written by hand: no library draws either."""

from __future__ import annotations

import functools
import math

import numpy as np


# ----------------------------------------------------------------------------- captions
@functools.lru_cache(maxsize=8)
def _font(size: int):
    from PIL import ImageFont

    return ImageFont.load_default(size=size)


def word_gap(size: int) -> float:
    """Pixels between two words of a caption in a font of ``size`` px: Pillow's default font
    (Aileron) has a space of 2 px at 10 px, narrower than some gaps between letters, so words
    ran together ("firstatstep52"); 0.6 of the font size reads as a space at every size."""
    return max(float(_font(size).getlength(" ")), 0.6 * size)


def caption(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    """``frame`` with ``lines`` written in white on a dark strip across its top; each space of a
    line is :func:`word_gap` wide (words are drawn one by one)."""
    from PIL import Image, ImageDraw

    img = Image.fromarray(frame)
    size = max(9, frame.shape[0] // 22)
    font, gap = _font(size), word_gap(size)
    strip = int(len(lines) * (size + 3) + 4)
    draw = ImageDraw.Draw(img, "RGBA")
    draw.rectangle([0, 0, img.width, strip], fill=(0, 0, 0, 150))
    for k, text in enumerate(lines):
        x, y = 4.0, 2 + k * (size + 3)
        for word in text.split(" "):  # "a  b" keeps its two spaces
            if word:
                draw.text((round(x), y), word, fill=(255, 255, 255, 255), font=font)
                x += font.getlength(word)
            x += gap
    return np.asarray(img)


def tile(frames: list[np.ndarray], cols: int) -> np.ndarray:
    """Frames of one size side by side, ``cols`` per row (missing tiles black)."""
    h, w, c = frames[0].shape
    rows = math.ceil(len(frames) / cols)
    out = np.zeros((rows * h, cols * w, c), dtype=np.uint8)
    for k, f in enumerate(frames):
        r, q = divmod(k, cols)
        out[r * h:(r + 1) * h, q * w:(q + 1) * w] = f
    return out
