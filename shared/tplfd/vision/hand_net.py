"""A small fully convolutional hand detector (centre heat map + box size + sub-cell offset).

CenterNet-style: for every cell of a grid of stride ``STRIDE`` on the (downscaled) image the net
predicts the probability that a hand's box centre lies there, the box size (log of width and
height in input pixels) and the centre's offset inside the cell.  About 150 K parameters; it runs
on a CPU in a few milliseconds per image.
"""

from __future__ import annotations

import cv2
import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

STRIDE = 8            # input pixels per output cell
INPUT_WIDTH = 320     # images are scaled to this width before detection


def _block(c_in: int, c_out: int, stride: int = 1, dilation: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride, padding=dilation, dilation=dilation, bias=False),
                         nn.BatchNorm2d(c_out), nn.ReLU(inplace=True))


class HandNet(nn.Module):
    """image (B, 3, H, W) in [0, 1], H and W multiples of 16 -> heat logits (B, 1, H/8, W/8),
    log size (B, 2, H/8, W/8), offset (B, 2, H/8, W/8)."""

    def __init__(self, width: int = 32) -> None:
        super().__init__()
        w = width
        self.down8 = nn.Sequential(_block(3, w // 2, 2), _block(w // 2, w, 2), _block(w, w), _block(w, w, 2))
        self.down16 = nn.Sequential(_block(w, 2 * w, 2), _block(2 * w, 2 * w, dilation=2),
                                    _block(2 * w, 2 * w, dilation=4), _block(2 * w, 2 * w, dilation=8))
        self.fuse = _block(3 * w, w)
        self.heat = nn.Conv2d(w, 1, 1)
        self.size = nn.Conv2d(w, 2, 1)
        self.offset = nn.Conv2d(w, 2, 1)
        nn.init.constant_(self.heat.bias, -4.0)       # few cells hold a centre

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        f8 = self.down8(x)
        f16 = F.interpolate(self.down16(f8), size=f8.shape[-2:], mode="bilinear", align_corners=False)
        f = self.fuse(torch.cat([f8, f16], dim=1))
        return self.heat(f), self.size(f), self.offset(f)


def to_input(image_bgr: np.ndarray) -> tuple[torch.Tensor, float]:
    """Scale an image to the net's input.

    image_bgr : array, shape (H, W, 3), uint8
    returns : tensor, shape (1, 3, h, w) (w = INPUT_WIDTH, padded to multiples of 16); the scale
        input pixels per image pixel
    """
    H, W = image_bgr.shape[:2]
    scale = INPUT_WIDTH / W
    h = max(16, int(round(H * scale)))
    small = cv2.resize(image_bgr, (INPUT_WIDTH, h), interpolation=cv2.INTER_AREA)
    padded = np.zeros((-(-h // 16) * 16, INPUT_WIDTH, 3), np.uint8)
    padded[:h] = small
    return _tensor(padded), scale


def _tensor(image_bgr: np.ndarray) -> torch.Tensor:
    """(H, W, 3) uint8 -> (1, 3, H, W) float in [0, 1]."""
    return torch.from_numpy(np.ascontiguousarray(image_bgr)).permute(2, 0, 1).float().div_(255.0)[None]


def decode(heat: torch.Tensor, size: torch.Tensor, offset: torch.Tensor, threshold: float,
           max_hands: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Boxes from the net's outputs for one image (batch of 1).

    returns : boxes (K, 4) (u0, v0, u1, v1) in input pixels, confidence (K,), best first
    """
    prob = torch.sigmoid(heat[0, 0])
    peaks = (prob == F.max_pool2d(prob[None, None], 3, 1, 1)[0, 0]) & (prob >= threshold)
    rows, cols = torch.nonzero(peaks, as_tuple=True)
    conf = prob[rows, cols]
    order = torch.argsort(conf, descending=True)[:max_hands]
    rows, cols, conf = rows[order], cols[order], conf[order]
    cu = (cols.float() + offset[0, 0, rows, cols]) * STRIDE
    cv = (rows.float() + offset[0, 1, rows, cols]) * STRIDE
    w = torch.exp(size[0, 0, rows, cols])
    h = torch.exp(size[0, 1, rows, cols])
    boxes = torch.stack([cu - w / 2, cv - h / 2, cu + w / 2, cv + h / 2], dim=1)
    return boxes.detach().numpy().astype(float), conf.detach().numpy().astype(float)


def targets(boxes: np.ndarray, grid: tuple[int, int]) -> tuple[np.ndarray, ...]:
    """Training targets of one image.

    boxes : array, shape (K, 4), input pixels;  grid : (h, w) output cells
    returns : heat (h, w) Gaussian peaks at the centres, size (2, h, w) log box size, offset
        (2, h, w) centre inside its cell, mask (h, w) 1 at the centre cells
    """
    gh, gw = grid
    heat = np.zeros((gh, gw), np.float32)
    size = np.zeros((2, gh, gw), np.float32)
    offset = np.zeros((2, gh, gw), np.float32)
    mask = np.zeros((gh, gw), np.float32)
    vv, uu = np.mgrid[0:gh, 0:gw]
    for u0, v0, u1, v1 in boxes:
        cu, cv = (u0 + u1) / 2 / STRIDE, (v0 + v1) / 2 / STRIDE
        iu, iv = min(gw - 1, int(cu)), min(gh - 1, int(cv))
        sigma = max(0.5, min(u1 - u0, v1 - v0) / STRIDE / 6)
        heat = np.maximum(heat, np.exp(-((uu - iu) ** 2 + (vv - iv) ** 2) / (2 * sigma ** 2)))
        size[:, iv, iu] = np.log([max(u1 - u0, 1.0), max(v1 - v0, 1.0)])
        offset[:, iv, iu] = [cu - iu, cv - iv]
        mask[iv, iu] = 1.0
    return heat, size, offset, mask


def loss(outputs, heat_t: torch.Tensor, size_t: torch.Tensor, offset_t: torch.Tensor,
         mask: torch.Tensor) -> torch.Tensor:
    """CenterNet loss: penalty-reduced focal loss on the heat map + L1 on size and offset at centres."""
    heat, size, offset = outputs
    prob = torch.sigmoid(heat[:, 0]).clamp(1e-4, 1 - 1e-4)
    positive = heat_t.eq(1.0).float()
    focal = -(positive * (1 - prob) ** 2 * torch.log(prob)
              + (1 - positive) * (1 - heat_t) ** 4 * prob ** 2 * torch.log(1 - prob))
    n = positive.sum().clamp(min=1.0)
    m = mask[:, None]
    regression = ((size - size_t).abs() * m).sum() + ((offset - offset_t).abs() * m).sum()
    return focal.sum() / n + 0.5 * regression / n
