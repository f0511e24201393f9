"""Teach a folder: demonstration images and paths on disk -> a task model saved as JSON.

    python examples/05_teach_a_folder.py demos/pick_place [--demos 4] [--out pick_place.model.json]

A demonstration folder is camera.json and demo_XX.png / demo_XX.csv pairs (tplfd.demos); a real
cell's folder is taught the same way (or with ``tplfd teach FOLDER``). Here the folder is written
first by the simulator when it does not exist yet (pick_place, the ideal top-view camera), then
read, checked and taught in one process: features, frames, Algorithms 1 and 2, TP-GMM.
"""

import argparse
import pathlib

from tplfd.demos import load_demo_folder
from tplfd.pipeline import TeachConfig, teach
from tplfd.sim import CellConfig, simulate


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folder", type=pathlib.Path)
    parser.add_argument("--demos", type=int, default=4, help="demonstrations simulated if the folder is new")
    parser.add_argument("--out", type=pathlib.Path, default=None, help="default: FOLDER/pick_place.model.json")
    args = parser.parse_args(argv)

    if not (args.folder / "camera.json").exists():
        simulate("pick_place", args.folder, n_demos=args.demos, n_scenes=0, cell=CellConfig(projection="top_view"))
    demos = load_demo_folder(args.folder)                     # InputError naming the file if one is malformed
    model, report = teach(demos, TeachConfig(hands="off"), task="pick_place")
    out = args.out or args.folder / "pick_place.model.json"
    model.save(out)
    print("\n".join(report.lines()))
    print(f"{len(demos.images)} demonstrations -> {out} (relevant frames: {', '.join(report.relevant)})")
    return model, report


if __name__ == "__main__":
    main()
