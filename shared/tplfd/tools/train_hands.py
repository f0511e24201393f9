"""Train the shipped hand detector on rendered hands; seeded, on one CPU core.

    python -m tplfd.tools.train_hands --out /tmp/stage1.pt --iterations 800 --seed 0
    python -m tplfd.tools.train_hands --out /tmp/stage2.pt --init /tmp/stage1.pt \
        --iterations 1000 --seed 1 --max-lr 1e-3
    python -m tplfd.tools.train_hands --out shared/tplfd/vision/hand_detector.pt \
        --init /tmp/stage2.pt --iterations 1000 --seed 2 --max-lr 5e-4
    # the three runs that made the shipped file (~12-15 min each on one loaded core), with the
    # data of this tool at 2003a31 (top-view scenes, textured looks only)
    python -m tplfd.tools.train_hands --measure shared/tplfd/vision/hand_detector.pt
    # hands found, confidences and errors on held-out scenes through both cameras (measure())

Half the training images are :func:`tplfd.sim.hand.render_hand_sample` (hands of every skin tone,
size, pose and rotation on random backgrounds), half are scenes of the simulated cell
(:data:`CELLS`: the pinhole and the ideal top view, every look and table, the light changing
between scenes): hand-free scenes of the other tasks with 0-2 hands drawn in at the camera's scale
at the hand's height, and hand-over scenes whose hand the renderer drew (its box from
``render_scene(hand_boxes=...)``), with 0-1 more; each under a light change of its own and mirrored
half of the time. The simulator draws bare hands only (no gloves). The weights file holds the state
dict and the input geometry.

What the shipped weights find, and the runs tried since: docs/accuracy.md ("The hand detector").
"""

from __future__ import annotations

import argparse
import logging
import pathlib
import time

import numpy as np
import torch

from tplfd.sim.cell import simulate_scene
from tplfd.sim.hand import draw_hand, render_hand_sample
from tplfd.sim.looks import LOOKS, TABLES, scene_light
from tplfd.sim.objects import part
from tplfd.sim.scene import PROJECTIONS, CellConfig, render_scene
from tplfd.sim.tasks import TASKS, make_task
from tplfd.vision.camera import Camera
from tplfd.vision.hands import CnnHandDetector
from tplfd.vision.hand_net import INPUT_WIDTH, STRIDE, HandNet, loss, targets, to_input

log = logging.getLogger(__name__)

SAMPLE_SIZE = (240, 320)     # rendered hand samples, pixels (H, W)
SCENE_POOL = 24              # hand-free task scenes used as backgrounds
HANDOVER_POOL = 24           # hand-over scenes, their hand drawn by the renderer (through the camera, lit)
HAND_LENGTH_M = (0.11, 0.20)
HAND_HEIGHT_M = part("hand").height
#: the cells the scenes are rendered in: both projections, every look and table (the light changes
#: between scenes as the simulator's defaults have it)
CELLS = [CellConfig(projection=projection, look=look, table=table)
         for projection in PROJECTIONS for look in LOOKS for table in TABLES]


def scene_sample(rng: np.random.Generator, pool: list[tuple[np.ndarray, np.ndarray, Camera]]):
    """A cell scene (hand-free, or a hand-over with its hand) with 0-2 more hands drawn in at the
    camera's scale at the hand's height, under a light change of its own.

    pool : (image (H, W, 3) BGR, boxes (K, 4) of the hands it holds, its camera)
    returns : image (H, W, 3) BGR, boxes (K', 4)
    """
    image, drawn, camera = pool[int(rng.integers(len(pool)))]
    image, boxes = image.copy(), list(drawn)
    z = camera.table_z + HAND_HEIGHT_M
    H, W = image.shape[:2]
    for _ in range(int(rng.integers(0, 3 - len(boxes)))):
        centre = np.array([rng.uniform(0.1 * W, 0.9 * W), rng.uniform(0.1 * H, 0.9 * H)])
        length = rng.uniform(*HAND_LENGTH_M) / camera.metres_per_pixel(centre[None], z)
        boxes.append(draw_hand(image, centre, length, float(rng.uniform(-np.pi, np.pi)), rng=rng))
    boxes = np.array(boxes, dtype=float).reshape(-1, 4)
    if rng.random() < 0.5:
        image = image[:, ::-1].copy()
        boxes = np.column_stack([W - boxes[:, 2], boxes[:, 1], W - boxes[:, 0], boxes[:, 3]])
    image = scene_light(image.astype(np.float32), rng, 0.1)
    return np.clip(image, 0, 255).astype(np.uint8), boxes


def scene_pool(seed: int) -> list[tuple[np.ndarray, np.ndarray, Camera]]:
    """Hand-free scenes of the other tasks and hand-over scenes with their hand's box, over CELLS."""
    names = [name for name in TASKS if name != "handover"]
    pool = []
    for k in range(SCENE_POOL):
        cell = CELLS[k % len(CELLS)]
        pool.append((simulate_scene(names[k % len(names)], seed=seed, index=k, cell=cell)[0],
                     np.zeros((0, 4)), cell.camera))
    handover = make_task("handover")
    for k in range(HANDOVER_POOL):
        cell = CELLS[(k + 1) % len(CELLS)]
        rng = np.random.default_rng([seed, 3, k])
        boxes: list = []
        image = render_scene(handover, handover.sample_poses(rng, cell.table_bounds), rng, cell, boxes)
        pool.append((image, np.array(boxes).reshape(-1, 4), cell.camera))
    return pool


def make_dataset(n_samples: int, seed: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """Images (N, 3, h, w) uint8 at the net's input size and boxes per image (K, 4) in input pixels."""
    rng = np.random.default_rng(seed)
    pool = scene_pool(seed)
    images, boxes = [], []
    for k in range(n_samples):
        if k % 2 == 0:
            image, box = render_hand_sample(rng, SAMPLE_SIZE)
        else:
            image, box = scene_sample(rng, pool)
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
        if step % max(1, iterations // 20) == 0:
            log.info("step %d/%d loss %.3f", step, iterations, np.mean(losses[-100:]))
    net.eval()
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"state_dict": net.state_dict(), "input_width": INPUT_WIDTH, "stride": STRIDE,
                "seed": seed, "samples": n_samples, "iterations": iterations}, out)
    return {"samples": n_samples, "iterations": iterations, "data_s": data_time,
            "total_s": time.perf_counter() - start, "final_loss": float(np.mean(losses[-100:]))}


MEASURE_SEED = 20261212      # held out: training draws its scenes from its own --seed (0-3 so far)


def measure(weights: pathlib.Path, seed: int = MEASURE_SEED, n_scenes: int = 24, n_empty: int = 6,
            threshold: float = 0.5) -> dict:
    """The detector of ``weights`` on held-out hand-over scenes through each projection (the looks
    in turn) and on hand-free scenes of other tasks.

    returns : per projection: hands found (the best detection within half a hand length of the hand,
        at ``threshold``), the true hand's confidence (least, mean; 0 if not seen at all), the most
        confident detection in the hand-free scenes, and the error (mm, mean / worst) of the found
        hand's box centre on the hand's plane
    """
    detector = CnnHandDetector(weights, threshold=0.05)
    handover, others = make_task("handover"), [name for name in TASKS if name != "handover"]
    figures = {}
    for projection in PROJECTIONS:
        found, confidence, errors, empty = 0, [], [], []
        for k in range(n_scenes):
            cell = CellConfig(projection=projection, look=LOOKS[k % len(LOOKS)])
            image, _, poses = simulate_scene("handover", seed=seed, index=k, cell=cell)
            camera, z = cell.camera, cell.camera.table_z + HAND_HEIGHT_M
            truth = poses["hand"][:2]
            reach = 0.5 * part("hand").length
            detections = detector.detect(image)
            xy = [camera.pixel_to_table(d.center[None], z)[0] for d in detections]
            near = [d.confidence for d, p in zip(detections, xy) if np.linalg.norm(p - truth) < reach]
            confidence.append(max(near, default=0.0))
            if detections and detections[0].confidence >= threshold and np.linalg.norm(xy[0] - truth) < reach:
                found += 1
                errors.append(1000 * np.linalg.norm(xy[0] - truth))
        for k in range(n_empty):
            cell = CellConfig(projection=projection, look=LOOKS[k % len(LOOKS)])
            image = simulate_scene(others[k % len(others)], seed=seed, index=k, cell=cell)[0]
            empty.append(max((d.confidence for d in detector.detect(image)), default=0.0))
        figures[projection] = {
            "found": f"{found}/{n_scenes}", "hand confidence least": min(confidence),
            "hand confidence mean": float(np.mean(confidence)), "hand-free scenes' best": max(empty),
            "error mm mean": float(np.mean(errors)) if errors else float("nan"),
            "error mm worst": max(errors, default=float("nan"))}
    return figures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, help="weights file to write (.pt)")
    parser.add_argument("--measure", type=pathlib.Path, metavar="WEIGHTS",
                        help="measure these weights on held-out scenes (tplfd.tools.train_hands.measure) "
                             "instead of training")
    parser.add_argument("--samples", type=int, default=3000)
    parser.add_argument("--iterations", type=int, default=1500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--init", type=pathlib.Path, help="start from these weights (a further run)")
    parser.add_argument("--max-lr", type=float, default=3e-3)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    if args.measure is not None:
        for projection, row in measure(args.measure).items():
            print(projection + ": " + ", ".join(f"{k} {v:.2f}" if isinstance(v, float) else f"{k} {v}"
                                                for k, v in row.items()))
        return 0
    if args.out is None:
        parser.error("--out is required to train")
    figures = train(args.out, args.samples, args.iterations, seed=args.seed, threads=args.threads,
                    init=args.init, max_lr=args.max_lr)
    print(", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in figures.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
