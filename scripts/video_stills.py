"""Stills of a recorded episode: chosen frames of an MP4, stacked into one PNG (for notes and READMEs).

Usage: python scripts/video_stills.py VIDEO.mp4 --frames 20,60,100 --out stills.png
Frame numbers count from 0; a negative one counts from the end (-1: the last frame).
"""

from __future__ import annotations

import argparse
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("video", type=Path, help="An MP4 written by --record or biadapt replay.")
    parser.add_argument("--frames", required=True, help="Comma-separated frame numbers (negative: from the end).")
    parser.add_argument("--out", type=Path, required=True, help="The PNG to write (the frames top to bottom).")
    args = parser.parse_args()

    import imageio.v2 as imageio
    import numpy as np
    from PIL import Image

    frames = list(imageio.get_reader(args.video).iter_data())
    try:
        chosen = [frames[int(k)] for k in args.frames.split(",")]
    except (ValueError, IndexError):
        parser.error(f"--frames {args.frames!r}: the video has {len(frames)} frames")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    # a 256-colour palette: renders of flat-shaded parts lose little, and the file is small enough to commit
    Image.fromarray(np.concatenate(chosen, axis=0)).quantize(256).save(args.out, optimize=True)
    print(f"wrote {args.out}: frames {args.frames} of {len(frames)}")


if __name__ == "__main__":
    main()
