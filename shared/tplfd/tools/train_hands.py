"""Train the shipped hand detector on rendered hands; seeded, on one CPU core.

    python -m tplfd.tools.train_hands --out /tmp/stage1.pt --iterations 800 --seed 0
    python -m tplfd.tools.train_hands --out /tmp/stage2.pt --init /tmp/stage1.pt \
        --iterations 1000 --seed 1 --max-lr 1e-3
    python -m tplfd.tools.train_hands --out shared/tplfd/vision/hand_detector.pt \
        --init /tmp/stage2.pt --iterations 1000 --seed 2 --max-lr 5e-4
    # the three runs that made the shipped file (~12-15 min each on one loaded core)

Half the training images are :func:`tplfd.sim.hand.render_hand_sample` (hands of every skin tone,
size, pose and rotation on random backgrounds), half are scenes of the simulated cell's tasks
without hands, with 0-2 hands drawn in at the cell's scale (so the table, the parts and the clutter
are seen as negatives).  The weights file holds the state dict and the input geometry.
"""

from __future__ import annotations

import argparse
import logging
import pathlib
import time

import cv2
import numpy as np
import torch

from tplfd.sim.cell import simulate_scene
from tplfd.sim.hand import draw_hand, render_hand_sample
from tplfd.sim.scene import CellConfig
from tplfd.sim.tasks import TASKS
from tplfd.vision.hand_net import INPUT_WIDTH, STRIDE, HandNet, loss, targets, to_input

log = logging.getLogger(__name__)

SAMPLE_SIZE = (240, 320)     # rendered hand samples, pixels (H, W)
SCENE_POOL = 40              # hand-free task scenes used as backgrounds
HAND_LENGTH_M = (0.11, 0.20)


def scene_sample(rng: np.random.Generator, pool: list[np.ndarray], metres_per_pixel: float):
    """A hand-free cell scene with 0-2 hands drawn in.  returns image (H, W, 3) BGR, boxes (K, 4)."""
    image = pool[int(rng.integers(len(pool)))].copy()
    if rng.random() < 0.5:
        image = image[:, ::-1].copy()
    H, W = image.shape[:2]
    boxes = []
    for _ in range(int(rng.integers(0, 3))):
        length = rng.uniform(*HAND_LENGTH_M) / metres_per_pixel
        centre = (rng.uniform(0.3 * length, W - 0.3 * length), rng.uniform(0.3 * length, H - 0.3 * length))
        boxes.append(draw_hand(image, centre, length, float(rng.uniform(-np.pi, np.pi)), rng=rng))
    return image, np.array(boxes, dtype=float).reshape(-1, 4)


def make_dataset(n_samples: int, seed: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """Images (N, 3, h, w) uint8 at the net's input size and boxes per image (K, 4) in input pixels."""
    rng = np.random.default_rng(seed)
    names = [name for name in TASKS if name != "handover"]
    pool = [simulate_scene(names[k % len(names)], seed=seed, index=k)[0] for k in range(SCENE_POOL)]
    metres_per_pixel = CellConfig().metres_per_pixel
    images, boxes = [], []
    for k in range(n_samples):
        if k % 2 == 0:
            image, box = render_hand_sample(rng, SAMPLE_SIZE)
        else:
            image, box = scene_sample(rng, pool, metres_per_pixel)
        tensor, scale = to_input(image)
        images.append((tensor[0] * 255).round().byte().numpy())
        boxes.append(box * scale)
    return np.stack(images), boxes


def train(out: pathlib.Path, n_samples: int = 3000, iterations: int = 1500, batch: int = 32, seed: int = 0,
          threads: int = 1, init: pathlib.Path | None = None, max_lr: float = 3e-3) -> dict:
    """Train (from ``init``'s weights if given) and save; returns the figures of the run."""
    torch.manual_seed(seed)
    torch.set_num_threads(threads)
    start = time.perf_counter()
    images, boxes = make_dataset(n_samples, seed)
    grid = (images.shape[2] // STRIDE, images.shape[3] // STRIDE)
    t = [targets(b, grid) for b in boxes]
    heat, size, offset, mask = (torch.from_numpy(np.stack([x[i] for x in t])) for i in range(4))
    data_time = time.perf_counter() - start
    log.info("%d samples in %.0f s", n_samples, data_time)
    net = HandNet()
    if init is not None:
        net.load_state_dict(torch.load(init, map_location="cpu", weights_only=True)["state_dict"])
    optimiser = torch.optim.AdamW(net.parameters(), lr=max_lr, weight_decay=1e-4)
    schedule = torch.optim.lr_scheduler.OneCycleLR(optimiser, max_lr=max_lr, total_steps=iterations)
    rng = np.random.default_rng(seed + 1)
    x_all = torch.from_numpy(images)
    losses = []
    net.train()
    for step in range(iterations):
        idx = torch.from_numpy(rng.choice(n_samples, batch, replace=False))
        x = x_all[idx].float() / 255.0
        x = x * torch.empty(batch, 1, 1, 1).uniform_(0.8, 1.2)           # exposure
        value = loss(net(x), heat[idx], size[idx], offset[idx], mask[idx])
        optimiser.zero_grad()
        value.backward()
        optimiser.step()
        schedule.step()
        losses.append(value.item())
        if step % 100 == 0:
            log.info("step %d/%d loss %.3f", step, iterations, np.mean(losses[-100:]))
    net.eval()
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"state_dict": net.state_dict(), "input_width": INPUT_WIDTH, "stride": STRIDE,
                "seed": seed, "samples": n_samples, "iterations": iterations}, out)
    return {"samples": n_samples, "iterations": iterations, "data_s": data_time,
            "total_s": time.perf_counter() - start, "final_loss": float(np.mean(losses[-100:]))}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, required=True, help="weights file to write (.pt)")
    parser.add_argument("--samples", type=int, default=3000)
    parser.add_argument("--iterations", type=int, default=1500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--init", type=pathlib.Path, help="start from these weights (a further run)")
    parser.add_argument("--max-lr", type=float, default=3e-3)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    figures = train(args.out, args.samples, args.iterations, seed=args.seed, threads=args.threads,
                    init=args.init, max_lr=args.max_lr)
    print(", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in figures.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
