"""Make the README's episode GIF from an episode video.

Usage::

    tpinfer-sim run drink --method tp --video drink.mp4
    python scripts/readme_gif.py drink.mp4 docs/episode.gif

Keeps every fifth frame (6 fps from the 30 fps video) at half size.
"""

from __future__ import annotations

import sys

import imageio.v3 as iio
import numpy as np
from PIL import Image


def main(src: str, dst: str, every: int = 5, scale: float = 0.5) -> None:
    frames = iio.imread(src)[::every]
    h, w = frames.shape[1:3]
    size = (int(w * scale), int(h * scale))
    small = [np.asarray(Image.fromarray(f).resize(size, Image.LANCZOS)) for f in frames]
    iio.imwrite(dst, small, duration=1000 * every / 30, loop=0)
    print(f"{dst}: {len(small)} frames at {size[0]}x{size[1]}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
