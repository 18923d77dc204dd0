"""The real-time path: temporal belief closed form, recogniser contact and belief (aerotact.perception.texture.runtime)."""

from dataclasses import dataclass

import numpy as np
import pytest

from aerotact.perception.texture.runtime import TemporalBelief, TextureRecognizer
from aerotact.types import TEXTURE_CLASSES

C = len(TEXTURE_CLASSES)


# ------------------------------------------------------------------ temporal belief


def test_belief_matches_closed_form_ema():
    rng = np.random.default_rng(0)
    P = rng.dirichlet(np.ones(C), size=25)
    b = TemporalBelief(C, memory=5.0)
    w = 5.0 / 6.0
    for k, p in enumerate(P):
        s = b.update(p)
        # s_k = w^k p_0 + (1 - w) sum_{j=1..k} w^(k-j) p_j
        ref = w**k * P[0] + (1 - w) * sum(w ** (k - j) * P[j] for j in range(1, k + 1))
        np.testing.assert_allclose(s, ref, atol=1e-12)
        assert s.sum() == pytest.approx(1.0)
    # the un-normalised paper form 5 s + p, normalised, is the same thing
    s_prev = b.s.copy()
    p = P[3]
    np.testing.assert_allclose(b.update(p), (5 * s_prev + p) / (5 * s_prev + p).sum())


def test_belief_reset_and_bad_input():
    b = TemporalBelief(C)
    b.update(np.eye(C)[2])
    assert b.argmax == 2
    b.reset()
    assert b.s is None and b.argmax == -1
    assert b.update(np.eye(C)[4]).argmax() == 4  # first frame after reset sets s_0 = p_0
    with pytest.raises(ValueError, match="likelihood"):
        b.update(np.ones(C - 1))
    with pytest.raises(ValueError, match="likelihood"):
        b.update(-np.ones(C))
    with pytest.raises(ValueError, match="memory"):
        TemporalBelief(C, memory=0)
    for bad in (np.zeros(C), np.r_[np.nan, np.ones(C - 1)], np.r_[np.inf, np.ones(C - 1)],
                np.r_[-1e-300, np.ones(C - 1)], np.ones((2, C))):
        with pytest.raises(ValueError, match="likelihood"):
            b.update(bad)
    q = np.r_[-0.0, np.ones(C - 1)] / (C - 1)
    np.testing.assert_array_equal(TemporalBelief(C).update(np.r_[-0.0, np.ones(C - 1)]), q / q.sum())  # -0.0 is >= 0


def test_belief_is_numpys_formula_bit_for_bit():
    """The beliefs are the array expressions' ``p / sum p`` then ``(5 s + p) / sum``, bit for
    bit, from float32 likelihoods (as the network gives them)."""
    P = np.random.default_rng(3).dirichlet(np.ones(C) * 0.3, size=200).astype(np.float32)
    b, s = TemporalBelief(C), None
    for p in P:
        q = p.astype(np.float64)
        q = q / q.sum()
        s = q if s is None else 5.0 * s + q
        s = s / s.sum()
        np.testing.assert_array_equal(b.update(p), s)


@dataclass
class _FakeModel:
    classes: tuple = TEXTURE_CLASSES

    def predict_proba(self, frames):
        raise AssertionError("not used")


def _p(cid, conf=0.9):
    p = np.full(C, (1 - conf) / (C - 1))
    p[cid] = conf
    return p


def test_recognizer_contact_likelihood_is_the_clipped_float32_value():
    """``p_contact`` is ``np.clip(1 - p_none, 0, 1)`` of the float32 likelihood, as a float: above
    1 and below 0 (a network's rounding) clipped, values in between exact."""
    rec = TextureRecognizer(_FakeModel())
    for k, p_none in enumerate([0.0, 1.0, 0.3, 1e-8, 0.99999994, -1e-7, 1.0000001, 2.0]):
        p = np.full(C, 0.1, np.float32)
        p[0] = p_none
        got = rec.update_probs(p, k / 30).p_contact
        want = float(np.clip(1.0 - p[0], 0.0, 1.0))
        assert type(got) is float and got == want, (p_none, got, want)


def test_recognizer_belief_covers_contact_and_resets():
    rec = TextureRecognizer(_FakeModel())
    dt = 1 / 30
    out = [rec.update_probs(_p(0), k * dt) for k in range(3)]
    assert all(o.texture == "none" and o.lambda_ == 0 for o in out)
    # contact: mostly marble_mosaic (3) with one diamond_vinyl (5) frame during the dwell
    seq = [3, 5, 3, 3, 3, 3]
    out = [rec.update_probs(_p(c), (3 + k) * dt) for k, c in enumerate(seq)]
    assert out[3].event is not None and out[3].event.kind == "contact_start"
    assert [o.in_contact for o in out] == [False, False, False, True, True, True]
    assert rec.belief.k == 6  # the 3 dwell frames were buffered and accumulated
    assert out[-1].texture == "marble_mosaic" and out[-1].lambda_ == 1
    out = [rec.update_probs(_p(0), (9 + k) * dt) for k in range(5)]
    assert any(o.event is not None and o.event.kind == "contact_end" for o in out)
    assert rec.belief.s is None and out[-1].texture == "none"
    np.testing.assert_array_equal(out[-1].belief, np.eye(C)[0])
