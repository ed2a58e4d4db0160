"""Word boundaries of the bundled GRID clips, by forced alignment of the known sentence.

Every GRID file name is its sentence code (command, colour, preposition, letter, digit, adverb:
``lbbc2a`` = "lay blue by c two again"). This script decodes each clip's own audio track (the
MPEG-1 file, through :func:`dynmodel.io.media.read_audio`, 16 kHz mono), force-aligns the known
six words with PocketSphinx's US-English acoustic model (``pip install pocketsphinx``, in the
``bench`` extra; 10 ms frames) and writes the start and end of every word, in seconds and in
video frames, to ``dynmodel/data/grid/annotations/word_boundaries.csv``. The tests, the demo and
``bench_word_timing.py`` read that file, so they need no PocketSphinx.

It checks itself against the one hand-checked word timing available, GRID's own ``.align`` file of
``id2_vcd_swwp2s`` (``--check PATH``; in the project's shared data folder), and prints the
difference at each of the seven boundaries.

Run::

    python benchmarks/word_boundaries.py --check ../shared/data/annotations/id2_vcd_swwp2s.align
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from dynmodel.alignment.word_timing import GRID_WORDS, grid_sentence
from dynmodel.io.media import read_audio

ROOT = Path(__file__).resolve().parents[1]
VIDEOS = ROOT / "dynmodel" / "data" / "grid" / "video"
OUT = ROOT / "dynmodel" / "data" / "grid" / "annotations" / "word_boundaries.csv"
FPS = 25.0
SPHINX_FRAME_S = 0.01


def force_align(samples: np.ndarray, rate: int, words: list[str]) -> list[tuple[str, float, float]]:
    """(word, start s, end s) of each word of ``words`` in ``samples`` (float, mono)."""
    from pocketsphinx import Decoder

    pcm = np.clip(np.round(samples * 32767.0), -32768, 32767).astype(np.int16)
    decoder = Decoder(samprate=rate, loglevel="ERROR")
    decoder.set_align_text(" ".join(words))
    decoder.start_utt()
    decoder.process_raw(pcm.tobytes(), full_utt=True)
    decoder.end_utt()
    segs = [s for s in decoder.seg() if s.word not in ("<s>", "</s>", "<sil>", "[NOISE]")]
    got = [s.word.split("(")[0] for s in segs]  # "white(2)": the dictionary's second pronunciation
    if got != list(words):
        raise RuntimeError(f"forced alignment returned {got}, expected {words}")
    return [(w, s.start_frame * SPHINX_FRAME_S, (s.end_frame + 1) * SPHINX_FRAME_S) for w, s in zip(words, segs)]


def read_grid_align(path: Path) -> pd.DataFrame:
    """GRID's ``.align`` format: start, end, word per line, units of 1/25,000 s."""
    rows = [line.split() for line in Path(path).read_text().splitlines() if line.strip()]
    return pd.DataFrame([(w, int(a) / 25000.0, int(b) / 25000.0) for a, b, w in rows if w != "sil"],
                        columns=["word", "start_s", "end_s"])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", type=Path, help="a GRID .align file of id2_vcd_swwp2s to compare with")
    parser.add_argument("-o", "--output", type=Path, default=OUT)
    args = parser.parse_args(argv)
    rows = []
    for video in sorted(VIDEOS.glob("*.mpg")):
        audio = read_audio(video, rate=16000)
        words = grid_sentence(video.stem)
        for k, (word, start, end) in enumerate(force_align(audio.samples, audio.rate, words)):
            rows.append({"clip": video.stem, "position": k + 1, "slot": GRID_WORDS[k], "word": word,
                         "start_s": round(start, 3), "end_s": round(end, 3),
                         "start_frame": round(start * FPS, 3), "end_frame": round(end * FPS, 3)})
    table = pd.DataFrame(rows)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.output, index=False)
    print(f"wrote {args.output} ({len(table)} words of {table['clip'].nunique()} clips)")
    if args.check:
        ref = read_grid_align(args.check)
        ours = table[table["clip"] == "id2_vcd_swwp2s"].reset_index(drop=True)
        b_ref = np.r_[ref["start_s"].to_numpy(), ref["end_s"].to_numpy()[-1]] * FPS
        b_ours = np.r_[ours["start_s"].to_numpy(), ours["end_s"].to_numpy()[-1]] * FPS
        diff = b_ours - b_ref
        print("GRID .align vs forced alignment, id2_vcd_swwp2s, boundaries in video frames:")
        for k, (a, b, d) in enumerate(zip(b_ref, b_ours, diff)):
            print(f"  boundary {k}: GRID {a:6.2f}  ours {b:6.2f}  difference {d:+.2f}")
        print(f"  mean absolute difference {np.abs(diff).mean():.2f} frames, largest {np.abs(diff).max():.2f}")


if __name__ == "__main__":
    main()
