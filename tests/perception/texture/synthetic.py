"""Camera-sized frames with a class-dependent stripe pattern (test helper; no simulator needed)."""

import numpy as np

from aerotact.types import TEXTURE_CLASSES

C = len(TEXTURE_CLASSES)


class SyntheticFrames:
    """A ``FrameSource`` of ``n_per_class`` (240, 320, 3) uint8 frames per class, seeded."""

    def __init__(self, n_per_class, seed):
        rng = np.random.default_rng(seed)
        self.labels = np.repeat(np.arange(C), n_per_class)
        self._f = []
        yy, xx = np.mgrid[0:240, 0:320]
        flat = np.full((240, 320), 120.0)
        self._ref = np.clip(np.stack([flat, flat * 0.9, flat * 1.1], -1) + rng.normal(0, 3, (240, 320, 3)),
                            0, 255).astype(np.uint8)
        for c in self.labels:
            base = 120 + (40 * np.sin(xx * (c + 1) / 20.0 + rng.uniform(0, 6))) if c else np.full((240, 320), 120.0)
            img = np.stack([base, base * 0.9, base * 1.1], -1) + rng.normal(0, 3, (240, 320, 3))
            self._f.append(np.clip(img, 0, 255).astype(np.uint8))

    def __len__(self):
        return len(self.labels)

    def frame(self, i):
        return self._f[i]

    def reference(self, i):
        """The no-contact frame (the flat class without its stripes, its own noise)."""
        return self._ref
