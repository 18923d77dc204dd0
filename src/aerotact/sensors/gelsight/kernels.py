"""Compiled per-pixel passes of the fast GelSight model (numba).

The contact mechanics and the LED shading are chains of some 20-40 NumPy passes over the
320 x 240 view, each reading and writing a 300 kB float32 temporary; here they are fused into
loops per pixel, in float32, with NumPy's casts of the Python constants (a Python float meets
a float32 array as float32). No fused multiply-add: numba leaves it off without ``fastmath``,
so every pass is a fixed sequence of IEEE operations (the same seed, the same bits).

Two kinds (each caller keeps its NumPy/OpenCV passes behind ``fused`` as the reference):

- bit for bit with the NumPy passes (exact operations only: +, -, *, /, sqrt, min, max, and
  NumPy's own search for ``interp``, its pairwise float32 sums and its linspace steps):
  ``hertz_height_parts``/``hertz_height_combine``, ``disc_box``, ``relief_inside``,
  ``relief_table``, ``relief_imprint``, ``contact_fields``, ``marker_coverage``,
  ``active_box``, ``noisy_uint8``, ``harmonic_cos`` (libm's cos, which NumPy's float64 cos is here);
- to the rounding level (issue 18's second step; the flights' statistics over 10 seeds before
  and after are in docs/performance.md): ``hertz_height`` (its own float32 asin and exp,
  within 2.3 and 1 ulp), ``contact_shading_gains`` (the weights factored: products in another
  order), ``apply_transmission`` (one product instead of OpenCV's passes), ``affine_bilinear``
  (exact bilinear weights instead of OpenCV's 1/32-px tables), ``gel_displacement`` (libm's exp
  and pow where NumPy has its own SIMD ones, the dot products without BLAS).

``AVAILABLE`` is False where numba does not import (then the callers use their NumPy
passes); ``tests/app/bench/test_equivalence.py`` checks both paths against each other.
``cache=True`` keeps the machine code between processes (the first call of a fresh install
compiles: about a second per kernel, see docs/performance.md).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["AVAILABLE", "active_box", "affine_bilinear", "apply_transmission", "contact_fields",
           "contact_shading_gains", "disc_box", "gel_displacement", "harmonic_cos", "hertz_height",
           "hertz_height_combine", "hertz_height_parts", "marker_coverage", "noisy_uint8", "relief_imprint",
           "relief_inside", "relief_table"]

from aerotact.jit import AVAILABLE
from aerotact.jit import njit as _jit


def _hertz_height_parts(x, y, cx, cy, a, a2, ell):  # pragma: no cover - compiled
    """Per pixel: the radius r = hypot(x - cx, y - cy) as glibc's ``hypotf`` computes it (the
    double sqrt of the double sum of squares, rounded once to float32: what ``np.hypot`` calls),
    r_out = max(r, a), the arcsin argument min(a / r_out, 1), sqrt(max(r_out^2 - a^2, 0))
    and the damping's exponent -((r_out - a) / l)^2; float32 (H, W) each."""
    h, w = x.shape
    one = np.float32(1.0)
    zero = np.float32(0.0)
    r = np.empty((h, w), np.float32)
    r_out = np.empty((h, w), np.float32)
    arg = np.empty((h, w), np.float32)
    root = np.empty((h, w), np.float32)
    expo = np.empty((h, w), np.float32)
    for i in range(h):
        for j in range(w):
            dx = np.float64(x[i, j] - cx)
            dy = np.float64(y[i, j] - cy)
            ri = np.float32(np.sqrt(dx * dx + dy * dy))
            r[i, j] = ri
            ro = ri if ri > a else a  # noqa: FURB136 - as np.maximum / np.minimum
            q = a / ro
            arg[i, j] = q if q < one else one  # noqa: FURB136 - as np.maximum / np.minimum
            s = ro * ro - a2
            root[i, j] = np.sqrt(s if s > zero else zero)  # noqa: FURB136 - as np.maximum / np.minimum
            r_out[i, j] = ro
            t = (ro - a) / ell
            expo[i, j] = -(t * t)
    return r, r_out, arg, root, expo


def _hertz_height_combine(r, r_out, asin, root, damp, a, d, two_a2, pi_R, two_R):  # pragma: no cover - compiled
    """height = d - r^2 / (2R) inside r < a, else ((2a^2 - r_out^2) asin + a root) / (pi R) damp."""
    h, w = r.shape
    out = np.empty((h, w), np.float32)
    for i in range(h):
        for j in range(w):
            ri = r[i, j]
            if ri < a:
                out[i, j] = d - ri * ri / two_R
            else:
                ro = r_out[i, j]
                v = (two_a2 - ro * ro) * asin[i, j] + a * root[i, j]
                out[i, j] = v / pi_R * damp[i, j]
    return out


hertz_height_parts = _jit(_hertz_height_parts)
hertz_height_combine = _jit(_hertz_height_combine)


def _marker_coverage(cov, kern, marker_px, half, ph):  # pragma: no cover - compiled
    """cov = max(cov, kernel of marker m) on each marker's square, clipped to the view, as
    ``FastRenderer._marker_coverage`` places them: the centre rounded to 1/ph px (half to
    even, as np.round), its whole pixel (floor) and phase, markers whose square misses the
    view skipped, marker m drawn with kernel ``m % len(kern)`` at its phase (``kern``
    (n, ph, ph, k * k) float32). Max is exact in any order: the kernels are read in place,
    not gathered into an (M, k, k) copy first."""
    h, w = cov.shape
    k = 2 * half + 1
    n_kern = kern.shape[0]
    for m in range(marker_px.shape[0]):
        qu = np.int64(np.rint(marker_px[m, 0] * ph))
        qv = np.int64(np.rint(marker_px[m, 1] * ph))
        bu, bv = qu // ph, qv // ph
        fu, fv = qu - bu * ph, qv - bv * ph
        if not (bu > -half - 1 and bu < w + half and bv > -half - 1 and bv < h + half):
            continue
        c0, r0 = bu - half, bv - half
        km = kern[m % n_kern, fv, fu]
        j0, j1 = max(0, -c0), min(k, w - c0)
        for i in range(max(0, -r0), min(k, h - r0)):
            row = cov[r0 + i, c0 + j0 : c0 + j1]  # (row slices, a select: vectorised)
            kr = km[i * k + j0 : i * k + j1]
            for j in range(j1 - j0):
                v = kr[j]
                row[j] = v if v > row[j] else row[j]


marker_coverage = _jit(_marker_coverage)


def _harmonic_cos(theta, harm, phase):  # pragma: no cover - compiled
    """out[h] = cos(harm[h] theta + phase[h]) for float64 ``theta`` of any shape (C order):
    libm's cos element by element, as NumPy's float64 cos computes it (checked bit for bit in
    the tests), without its loop's overhead; (len(harm),) + theta.shape float64."""
    t = theta.reshape(-1)
    out = np.empty((harm.shape[0], t.size))
    for h in range(harm.shape[0]):
        m = np.float64(harm[h])
        ph = phase[h]
        o = out[h]
        for j in range(t.size):
            o[j] = math.cos(m * t[j] + ph)
    return out


harmonic_cos = _jit(_harmonic_cos)


# ---- rounding-level passes (not bit for bit with the NumPy/OpenCV formulation they replace) ----
# The passes below change results at the rounding level (their own transcendentals, exact
# bilinear weights instead of OpenCV's 1/32-pixel tables, sums in another order); the
# flights' statistics over 10 seeds before and after are in docs/performance.md.


def _border_index(i, n, wrap):  # pragma: no cover - compiled
    """Index i of an axis of n pixels continued periodically (wrap) or mirrored (-1 -> 0)."""
    if wrap:
        return i % n
    if i < 0:
        return -i - 1
    if i >= n:
        return 2 * n - 1 - i
    return i


def _wrap_index(i, n):  # pragma: no cover - compiled
    """``i % n`` (n > 0) by adding or subtracting ``n``: the warps' samples lie within a period
    or two of the extent, where this takes a step or two instead of an integer division."""
    while i < 0:
        i += n
    while i >= n:
        i -= n
    return i


def _affine_bilinear(src, r_off, c_off, ext_h, ext_w, wrap, m, r0, r1, c0, c1):  # pragma: no cover - compiled
    """out[i, j] = src sampled bilinearly at (x, y) = m @ (c0 + j, r0 + i, 1), float32 (r1 - r0, c1 - c0).

    ``src`` holds rows ``r_off ..`` and columns ``c_off ..`` of an image of extent
    (ext_h, ext_w) (pixel centres at integers, as OpenCV's warps); outside that extent it
    is continued periodically (``wrap``, OpenCV's BORDER_WRAP) or mirrored with the edge
    pixel repeated (OpenCV's BORDER_REFLECT). The weights are exact (float64), not OpenCV's
    1/32-pixel tables. Indices outside ``src`` are clamped to it (the caller hands a
    ``src`` that holds every pixel read)."""
    out = np.empty((r1 - r0, c1 - c0), np.float32)
    hs, ws = src.shape
    for i in range(r1 - r0):
        v = np.float64(r0 + i)
        for j in range(c1 - c0):
            u = np.float64(c0 + j)
            x = m[0, 0] * u + m[0, 1] * v + m[0, 2]
            y = m[1, 0] * u + m[1, 1] * v + m[1, 2]
            xf = np.floor(x)
            yf = np.floor(y)
            fx = x - xf
            fy = y - yf
            xi = np.int64(xf)
            yi = np.int64(yf)
            xs = xi - c_off
            ys = yi - r_off
            if 0 <= xs and xs + 1 < ws and 0 <= ys and ys + 1 < hs and xi + 1 < ext_w and yi + 1 < ext_h:
                # all four inside src and the extent (src is a part of it): no border, no clamp
                top = (1.0 - fx) * src[ys, xs] + fx * src[ys, xs + 1]
                bot = (1.0 - fx) * src[ys + 1, xs] + fx * src[ys + 1, xs + 1]
                out[i, j] = np.float32((1.0 - fy) * top + fy * bot)
                continue
            if 0 <= xi and xi + 1 < ext_w and 0 <= yi and yi + 1 < ext_h:
                xa, xb, ya, yb = xi, xi + 1, yi, yi + 1
            elif wrap:  # (the periodic border without _border_index's four divisions)
                xa = _wrap_index(xi, ext_w)
                ya = _wrap_index(yi, ext_h)
                xb = xa + 1 if xa + 1 < ext_w else 0
                yb = ya + 1 if ya + 1 < ext_h else 0
            else:
                xa, xb = _border_index(xi, ext_w, wrap), _border_index(xi + 1, ext_w, wrap)
                ya, yb = _border_index(yi, ext_h, wrap), _border_index(yi + 1, ext_h, wrap)
            xa = min(max(xa - c_off, 0), ws - 1)
            xb = min(max(xb - c_off, 0), ws - 1)
            ya = min(max(ya - r_off, 0), hs - 1)
            yb = min(max(yb - r_off, 0), hs - 1)
            top = (1.0 - fx) * src[ya, xa] + fx * src[ya, xb]
            bot = (1.0 - fx) * src[yb, xa] + fx * src[yb, xb]
            out[i, j] = np.float32((1.0 - fy) * top + fy * bot)
    return out


_border_index = _jit(_border_index)
_wrap_index = _jit(_wrap_index)
affine_bilinear = _jit(_affine_bilinear)


def _gel_displacement(pts_mm, out, cx, cy, a, a2, a3, c, decay, rg_p0, ex0, ex1, shear, k_a, c1_a, s_a, k_c, c1_c, s_c,
                      c2, c3, twist):  # pragma: no cover - compiled
    """``GelDisplacement.__call__`` point by point into ``out`` (N, 2) [mm] for ``pts_mm`` (N, 2)
    [mm]: the same operations in the same order on Python's scalars (``a2`` = a*a, ``a3`` = a**3;
    per Cerruti term of radius R: ``k`` = pi q0 / (32 G R), ``c1`` = 4 (2 - nu) R**2, ``s`` = 2 k nu;
    ``c2`` = 4 - 3 nu, ``c3`` = 4 - nu). libm's hypot, exp and pow and the dot products in index
    order, where NumPy runs its own SIMD exp and pow and BLAS: equal to the rounding level."""
    for i in range(pts_mm.shape[0]):
        rx = pts_mm[i, 0] * 1e-3 - cx
        ry = pts_mm[i, 1] * 1e-3 - cy
        r = math.hypot(rx, ry)
        rs = max(r, 1e-12)
        hx = rx / rs
        hy = ry / rs
        outside = r > a
        damp = 1.0
        if outside:
            e = (r - a) / decay
            damp = math.exp(-(e * e))
            shape = a2 / rs
        else:
            rho = min(r / a, 1.0)
            shape = a * (1.0 - (1.0 - rho * rho) ** 1.5) / max(rho, 1e-12)
        u_r = rg_p0 * shape * damp
        o0 = 0.0 + u_r * hx
        o1 = 0.0 + u_r * hy
        if shear:
            x = rx * ex0 + ry * ex1
            y = rx * -ex1 + ry * ex0
            sc = min(1.0, a / rs)
            xs = x * sc
            ys = y * sc
            ux = k_a * (c1_a - c2 * (xs * xs) - c3 * (ys * ys)) * sc
            uy = s_a * xs * ys * sc
            if c > 0.0:
                sc = min(1.0, c / rs)
                xs = x * sc
                ys = y * sc
                ux = ux - k_c * (c1_c - c2 * (xs * xs) - c3 * (ys * ys)) * sc
                uy = uy - s_c * xs * ys * sc
            ux = ux * damp
            uy = uy * damp
            o0 = o0 + (ux * ex0 + uy * -ex1)
            o1 = o1 + (ux * ex1 + uy * ex0)
        if twist != 0.0:
            u_t = twist * (a3 / (rs * rs) if outside else r) * damp
            o0 = o0 + u_t * -hy
            o1 = o1 + u_t * hx
        out[i, 0] = o0 * 1e3
        out[i, 1] = o1 * 1e3


gel_displacement = _jit(_gel_displacement)


def _asin01(x):  # pragma: no cover - compiled
    """arcsin of a float32 x in [0, 1], within 2.3 ulp (NumPy's float32 arcsin: 3.1 ulp here):
    the odd minimax polynomial of asin on [0, 1/2] (Cephes' coefficients), and beyond 1/2
    asin x = pi/2 - 2 asin(sqrt((1 - x) / 2)). Branch-free enough for the compiler to vectorise."""
    f32 = np.float32
    big = x > f32(0.5)
    z = f32(0.5) * (f32(1.0) - x) if big else x * x
    s = np.sqrt(z) if big else x
    p = ((((f32(4.2163199048e-2) * z + f32(2.4181311049e-2)) * z + f32(4.5470025998e-2)) * z
          + f32(7.4953002686e-2)) * z + f32(1.6666752422e-1)) * z * s + s
    return f32(1.5707963267948966) - f32(2.0) * p if big else p


_POW2_NEG = (2.0 ** -np.arange(127.0)).astype(np.float32)  # 2^-n, n = 0..126


def _exp_neg(x, pow2):  # pragma: no cover - compiled
    """exp of a float32 x <= 0, within 1 ulp down to 2^-126 (0 below; NumPy: 2.1 ulp): x = n ln2 + r,
    |r| <= ln2 / 2, exp r by its degree-7 minimax polynomial (Cephes' coefficients), times 2^n
    (``pow2`` = the table of 2^-m, m = 0..126, which the selects below reproduce; kept as the
    argument for the callers)."""
    f32 = np.float32
    one = f32(1.0)
    n = np.floor(x * f32(1.44269504088896341) + f32(0.5))
    under = n < f32(-126.0)
    n = max(n, f32(-126.0))
    r = x - n * f32(0.693359375) - n * f32(-2.12194440e-4)
    z = r * r
    y = (((((f32(1.9875691500e-4) * r + f32(1.3981999507e-3)) * r + f32(8.3334519073e-3)) * r
           + f32(4.1665795894e-2)) * r + f32(1.6666665459e-1)) * r + f32(5.0000001201e-1)) * z + r + f32(1.0)
    # 2^n, n = -m, from the bits of m by selects (exact powers of two: the value of pow2[m]),
    # so that the compiler vectorises the loop (a table lookup is a gather)
    m = np.int32(-n)
    s = ((f32(0.5) if m & 1 else one) * (f32(0.25) if m & 2 else one) * (f32(2.0**-4) if m & 4 else one)
         * (f32(2.0**-8) if m & 8 else one) * (f32(2.0**-16) if m & 16 else one)
         * (f32(2.0**-32) if m & 32 else one) * (f32(2.0**-64) if m & 64 else one))
    return f32(0.0) if under else y * s


_asin01 = _jit(_asin01)
_exp_neg = _jit(_exp_neg)


def _hertz_height(x, y, cx, cy, a, a2, d, ell, two_a2, pi_R, two_R, pow2):  # pragma: no cover - compiled
    """The radius map r and the Hertz height map of ``GelContactModel._normal_fields`` in one
    pass, float32 (H, W) each: d - r^2 / (2R) inside r < a, else ((2a^2 - r_out^2) asin(a / r_out)
    + a sqrt(r_out^2 - a^2)) / (pi R) exp(-((r_out - a) / l)^2), r_out = max(r, a). Its own
    asin and exp (:func:`_asin01`, :func:`_exp_neg`; ``pow2`` = ``_POW2_NEG``), not NumPy's SIMD
    routines: equal to the NumPy passes to the rounding level."""
    h, w = x.shape
    one = np.float32(1.0)
    zero = np.float32(0.0)
    r = np.empty((h, w), np.float32)
    out = np.empty((h, w), np.float32)
    q = np.empty(w, np.float32)
    root = np.empty(w, np.float32)
    e = np.empty(w, np.float32)
    # row by row, one simple loop per step, so that the compiler vectorises each
    for i in range(h):
        for j in range(w):
            dx = np.float64(x[i, j] - cx)
            dy = np.float64(y[i, j] - cy)
            r[i, j] = np.float32(np.sqrt(dx * dx + dy * dy))
        for j in range(w):
            ro = max(r[i, j], a)
            q[j] = min(a / ro, one)
            root[j] = np.sqrt(max(ro * ro - a2, zero))
            t = (ro - a) / ell
            e[j] = -(t * t)
        for j in range(w):
            q[j] = _asin01(q[j])
        for j in range(w):
            e[j] = _exp_neg(e[j], pow2)
        for j in range(w):
            ri = r[i, j]
            ro = max(ri, a)
            inner = d - ri * ri / two_R
            outer = ((two_a2 - ro * ro) * q[j] + a * root[j]) / pi_R * e[j]
            out[i, j] = inner if ri < a else outer
    return r, out


_hertz_height_c = _jit(_hertz_height)


def hertz_height(x, y, cx, cy, a, d, R, ell):
    """:func:`_hertz_height`, compiled, for Python floats a, d, R, ell [mm]: the constants
    a^2, 2a^2, pi R and 2R formed in double and rounded once to float32, as NumPy casts them
    (the edge's sqrt(r^2 - a^2) cancels: a^2 rounded otherwise moves it by far more than an ulp)."""
    f = np.float32
    return _hertz_height_c(x, y, f(cx), f(cy), f(a), f(a * a), f(d), f(ell), f(2 * a * a), f(np.pi * R),
                           f(2 * R), _POW2_NEG)


def _contact_shading_gains(h, r0, r1, c0, c1, p, p2, led, shade0, gain, fv, bg, img):  # pragma: no cover - compiled
    """img[y, x, c] = bg[y, x, c] + sum_k gain[c, k] fv[k, y, x] (max(n . l_k, 0) - n0 . l_k) over
    the box rows r0:r1, columns c0:c1 of the height map ``h`` (H, W), the normals from
    np.gradient of the box (central differences inside, one-sided at the box edges); row by row
    in contiguous buffers, so that the compiler can vectorise each pass. The renderer's weight
    maps factored, W[c, k] vig = gain[c, k] fv[k] (``fv[k]`` = LED k's falloff times the
    vignetting, (3, H, W)): three maps read per pixel instead of ten. Products in another order
    than W[c, k] d_k vig: equal to the rounding level.
    Writes ``img`` = ``bg`` plus the change (the background's copy and the sum in one pass)."""
    for y in range(img.shape[0]):
        if y < r0 or y >= r1:
            img[y] = bg[y]
        else:
            img[y, :c0] = bg[y, :c0]
            img[y, c1:] = bg[y, c1:]
    zero = np.float32(0.0)
    one = np.float32(1.0)
    wb = c1 - c0
    gx = np.empty(wb, np.float32)
    gy = np.empty(wb, np.float32)
    e0 = np.empty(wb, np.float32)
    e1 = np.empty(wb, np.float32)
    e2 = np.empty(wb, np.float32)
    lx0, ly0, lz0 = led[0, 0], led[0, 1], led[0, 2]
    lx1, ly1, lz1 = led[1, 0], led[1, 1], led[1, 2]
    lx2, ly2, lz2 = led[2, 0], led[2, 1], led[2, 2]
    s00, s01, s02 = shade0[0], shade0[1], shade0[2]
    g00, g01, g02 = gain[0, 0], gain[0, 1], gain[0, 2]
    g10, g11, g12 = gain[1, 0], gain[1, 1], gain[1, 2]
    g20, g21, g22 = gain[2, 0], gain[2, 1], gain[2, 2]
    for y in range(r0, r1):
        if y == r0:
            up, dn, dy = y + 1, y, p
        elif y == r1 - 1:
            up, dn, dy = y, y - 1, p
        else:
            up, dn, dy = y + 1, y - 1, p2
        # (row slices and the LEDs' constants hoisted, one buffer per LED: the same
        # operations per pixel, in a form the compiler vectorises; about 2x faster)
        hu = h[up, c0:c1]
        hd = h[dn, c0:c1]
        hr = h[y, c0:c1]
        for j in range(wb):
            gy[j] = (hu[j] - hd[j]) / dy
        gx[0] = (hr[1] - hr[0]) / p
        for j in range(1, wb - 1):
            gx[j] = (hr[j + 1] - hr[j - 1]) / p2
        gx[wb - 1] = (hr[wb - 1] - hr[wb - 2]) / p
        f0 = fv[0, y, c0:c1]
        f1 = fv[1, y, c0:c1]
        f2 = fv[2, y, c0:c1]
        for j in range(wb):
            a = gx[j]
            b = gy[j]
            inv = one / np.sqrt(one + a * a + b * b)
            s = (lz0 - lx0 * a - ly0 * b) * inv
            e0[j] = (max(s, zero) - s00) * f0[j]
            s = (lz1 - lx1 * a - ly1 * b) * inv
            e1[j] = (max(s, zero) - s01) * f1[j]
            s = (lz2 - lx2 * a - ly2 * b) * inv
            e2[j] = (max(s, zero) - s02) * f2[j]
        bgr = bg[y, c0:c1]
        out = img[y, c0:c1]
        for j in range(wb):
            a, b, cc = e0[j], e1[j], e2[j]
            out[j, 0] = bgr[j, 0] + (g00 * a + g01 * b + g02 * cc)
            out[j, 1] = bgr[j, 1] + (g10 * a + g11 * b + g12 * cc)
            out[j, 2] = bgr[j, 2] + (g20 * a + g21 * b + g22 * cc)


contact_shading_gains = _jit(_contact_shading_gains)


def _active_box(h, thr):  # pragma: no cover - compiled
    """First and last row and column of ``h`` (H, W) with h > thr (float32), as
    (r_first, r_last, c_first, c_last); r_first = -1 where there is none."""
    rows, cols = h.shape
    r_first, r_last, c_first, c_last = -1, -1, cols, -1
    for i in range(rows):
        lo = -1
        for j in range(cols):
            if h[i, j] > thr:
                lo = j
                break
        if lo < 0:
            continue
        if r_first < 0:
            r_first = i
        r_last = i
        c_first = min(c_first, lo)
        for j in range(cols - 1, max(lo, c_last) - 1, -1):  # the last one, if right of c_last
            if h[i, j] > thr:
                c_last = j
                break
    return r_first, r_last, c_first, c_last


active_box = _jit(_active_box)


def _apply_transmission(img, cov, opacity):  # pragma: no cover - compiled
    """img[y, x, c] *= 1 - opacity[c] cov[y, x] (markers' ink), in place."""
    h, w = cov.shape
    o0, o1, o2 = opacity[0], opacity[1], opacity[2]
    one = np.float32(1.0)
    flat = img.reshape(-1)
    c = cov.reshape(-1)
    for i in range(h * w):  # (no branch on cov = 0: the factor is exactly 1 there; ~1.2x faster)
        cv = c[i]
        flat[3 * i] *= one - o0 * cv
        flat[3 * i + 1] *= one - o1 * cv
        flat[3 * i + 2] *= one - o2 * cv


apply_transmission = _jit(_apply_transmission)


def _noisy_uint8(img, bank, start):  # pragma: no cover - compiled
    """cv2.convertScaleAbs(img + bank[start:start + img.size]) in one pass, bit for bit: the
    float32 sum, its magnitude rounded half to even, saturated to [0, 255]; ``img`` (H, W, 3)
    float32 is left as it is. Exact operations only."""
    h, w, c = img.shape
    out = np.empty((h, w, c), np.uint8)
    flat = img.reshape(-1)
    o = out.reshape(-1)
    b = bank[start : start + flat.size]  # (a slice from 0 and hoisted bounds: vectorised, ~3x faster)
    lo, hi = np.float32(0.0), np.float32(255.0)
    for i in range(flat.size):
        v = np.rint(abs(flat[i] + b[i]))
        o[i] = np.uint8(min(max(v, lo), hi))
    return out


noisy_uint8 = _jit(_noisy_uint8)


def _interp_index(x, xp, guess):  # pragma: no cover - compiled
    """The largest j with xp[j] <= x (-1 below xp[0], len(xp) above xp[-1]) for a non-decreasing
    xp: NumPy's interp search, trying ``guess`` and the interval after it first."""
    n = xp.shape[0]
    if x > xp[n - 1]:
        return n
    if x < xp[0]:
        return -1
    if x == xp[n - 1]:
        return n - 1
    if 0 <= guess < n - 1 and xp[guess] <= x < xp[guess + 1]:
        return guess
    if 0 <= guess < n - 2 and xp[guess + 1] <= x < xp[guess + 2]:
        return guess + 1
    lo, hi = 0, n
    while lo < hi:
        mid = lo + ((hi - lo) >> 1)
        if x >= xp[mid]:
            lo = mid + 1
        else:
            hi = mid
    return lo - 1


def _relief_imprint(t, p_hertz, p_full, t_max, span, xp, fp):  # pragma: no cover - compiled
    """The relief level the gel reaches and the imprint of ``GelContactModel._normal_fields`` in
    one pass, bit for bit: level = t_max - clip(p / p_full, 0, 1) span and max(t, level) in float32
    (the float32 casts of the Python constants), minus np.interp(level, xp, fp) in float64 as
    NumPy's interp computes it (its slopes table, its search, its special cases), rounded to
    float32. Exact operations only. Returns (level, imprint), float32 (h, w) each."""
    h, w = t.shape
    n = xp.shape[0]
    slopes = np.empty(n - 1)
    for k in range(n - 1):
        slopes[k] = (fp[k + 1] - fp[k]) / (xp[k + 1] - xp[k])
    level = np.empty((h, w), np.float32)
    imprint = np.empty((h, w), np.float32)
    zero, one = np.float32(0.0), np.float32(1.0)
    x_last, y_last = xp[n - 1], np.float32(fp[n - 1])
    k = 0
    for i in range(h):
        for j in range(w):
            q = p_hertz[i, j] / p_full
            q = min(max(q, zero), one)
            lv = t_max - q * span
            level[i, j] = lv
            x = np.float64(lv)
            if x == x_last:  # (no pressure, outside the disc: the search would end at n - 1)
                tv = t[i, j]
                imprint[i, j] = (tv if tv > lv else lv) - y_last  # noqa: FURB136 - as np.maximum
                continue
            k = _interp_index(x, xp, k)
            if k == -1:
                y = fp[0]
            elif k >= n - 1:
                y = fp[n - 1]
            elif xp[k] == x:
                y = fp[k]
            else:
                s = slopes[k]
                y = s * (x - xp[k]) + fp[k]
                if np.isnan(y):
                    y = s * (x - xp[k + 1]) + fp[k + 1]
                    if np.isnan(y) and fp[k] == fp[k + 1]:
                        y = fp[k]
            tv = t[i, j]
            imprint[i, j] = (tv if tv > lv else lv) - np.float32(y)  # noqa: FURB136 - as np.maximum
    return level, imprint


_interp_index = _jit(_interp_index)
relief_imprint = _jit(_relief_imprint)


# ---- the contact box in a few passes (bit for bit with the NumPy passes they replace) ----------


def _pairwise_block(a, lo, n):  # pragma: no cover - compiled
    """NumPy's pairwise sum of a run of at most 128: below 8 in order, else eight interleaved
    float32 accumulators combined as a tree, then the rest in order."""
    if n < 8:
        res = np.float32(0.0)
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    end = n - (n % 8)
    while i < end:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


def _pairwise_sum(a, lo, n):  # pragma: no cover - compiled
    """a[lo:lo + n].sum() of a 1-D float32 array as NumPy sums it: its pairwise summation
    (``pairwise_sum`` of numpy's loops_utils: runs of up to 128 by :func:`_pairwise_block`,
    longer runs split at half, rounded down to a multiple of 8, the halves added left + right),
    bit for bit (checked against ``np.add.reduce`` in the tests). The recursion walked with an
    explicit stack: numba's cache does not load recursive functions safely."""
    if n <= 128:
        return _pairwise_block(a, lo, n)
    s_lo = np.empty(64, np.int64)
    s_n = np.empty(64, np.int64)
    s_left = np.empty(64, np.float32)  # the left half's sum, once known
    s_state = np.empty(64, np.int64)  # 0: left half pending, 1: right half pending
    d = 0
    s_lo[0], s_n[0], s_state[0] = lo, n, 0
    while True:
        m = s_n[d]
        if m > 128:  # descend into the left half
            n2 = m // 2
            n2 -= n2 % 8
            s_lo[d + 1], s_n[d + 1], s_state[d + 1] = s_lo[d], n2, 0
            d += 1
            continue
        v = _pairwise_block(a, s_lo[d], m)
        d -= 1
        while d >= 0:  # hand the value up: a left half starts its right half, a right half adds up
            if s_state[d] == 0:
                s_left[d] = v
                s_state[d] = 1
                n2 = s_n[d] // 2
                n2 -= n2 % 8
                s_lo[d + 1], s_n[d + 1], s_state[d + 1] = s_lo[d] + n2, s_n[d] - n2, 0
                d += 1
                break
            v = s_left[d] + v
            d -= 1
        if d < 0:
            return v


_pairwise_block = _jit(_pairwise_block)
_pairwise_sum = _jit(_pairwise_sum)


def _disc_box(r, r0, r1, c0, c1, a, p0):  # pragma: no cover - compiled
    """On the box rows r0:r1, columns c0:c1 of the radius map ``r`` (H, W): the disc r < a and
    the Hertz pressure p0 sqrt(max(1 - (r / a)^2, 0)), float32 ``a``
    and ``p0`` (NumPy's casts); (bool, float32) arrays of the box's shape, contiguous."""
    hb, wb = r1 - r0, c1 - c0
    one = np.float32(1.0)
    zero = np.float32(0.0)
    inside = np.empty((hb, wb), np.bool_)
    p = np.empty((hb, wb), np.float32)
    for i in range(hb):
        rr, ins, pr = r[r0 + i, c0:c1], inside[i], p[i]  # (row slices: vectorised)
        for j in range(wb):
            ri = rr[j]
            ins[j] = ri < a
            q = ri / a
            s = one - q * q
            pr[j] = p0 * np.sqrt(s if s > zero else zero)  # noqa: FURB136 - as np.maximum / np.minimum
    return inside, p


def _relief_inside(t, inside, p, p2):  # pragma: no cover - compiled
    """The relief under the disc in one pass: ``t[inside]`` (row-major), its slopes
    ``np.hypot(gx, gy)[inside]`` (``np.gradient`` of the box ``t``, then the hypot as glibc's
    hypotf computes it: the double sqrt of the double sum of squares), and the max and min of
    ``t[inside]`` (float32; 0 where nothing is inside). Boxes of 2 x 2 px or more."""
    hb, wb = t.shape
    t_in = np.empty(hb * wb, np.float32)
    slopes = np.empty(hb * wb, np.float32)
    t_max = np.float32(-np.inf)
    t_min = np.float32(np.inf)
    n = 0
    for i in range(hb):
        for j in range(wb):
            if not inside[i, j]:
                continue
            tv = t[i, j]
            t_in[n] = tv
            t_max = max(t_max, tv)
            t_min = min(t_min, tv)
            if hb == 1:
                gy = np.float32(np.nan)  # np.gradient needs 2 points: the callers do not come here
            elif i == 0:
                gy = (t[1, j] - t[0, j]) / p
            elif i == hb - 1:
                gy = (t[hb - 1, j] - t[hb - 2, j]) / p
            else:
                gy = (t[i + 1, j] - t[i - 1, j]) / p2
            if wb == 1:
                gx = np.float32(np.nan)
            elif j == 0:
                gx = (t[i, 1] - t[i, 0]) / p
            elif j == wb - 1:
                gx = (t[i, wb - 1] - t[i, wb - 2]) / p
            else:
                gx = (t[i, j + 1] - t[i, j - 1]) / p2
            dx, dy = np.float64(gx), np.float64(gy)
            slopes[n] = np.float32(np.sqrt(dx * dx + dy * dy))
            n += 1
    if n == 0:
        t_max = t_min = np.float32(0.0)
    return t_in[:n], slopes[:n], t_max, t_min


def _relief_table(t_in, start, stop):  # pragma: no cover - compiled
    """The imprint's mean table of ``GelContactModel._normal_fields``, bit for bit:
    ``table_l = np.linspace(start, stop, 33, dtype=np.float32)`` (NumPy's float64 steps, the
    end point set to ``stop``) and ``np.maximum(t_in[None, ::7], table_l[:, None]).mean(axis=1)``
    (each row's float32 pairwise sum, divided in float64 by the count as NumPy's mean does,
    rounded to float32), without the (33, n / 7) temporary. Float64 (33,) each."""
    num = 33
    div = num - 1
    delta = stop - start
    step = delta / div
    table = np.empty(num, np.float32)
    for k in range(num):
        y = (k / div) * delta if step == 0.0 else k * step
        table[k] = np.float32(y + start)
    table[num - 1] = np.float32(stop)
    m = (t_in.shape[0] + 6) // 7
    sub = np.empty(m, np.float32)
    row = np.empty(m, np.float32)
    for j in range(m):
        sub[j] = t_in[7 * j]
    mean = np.empty(num, np.float64)
    for k in range(num):
        lv = table[k]
        for j in range(m):
            v = sub[j]
            row[j] = v if v > lv else lv  # noqa: FURB136 - as np.maximum (its second operand on a tie)
        s = np.float32(0.0) + _pairwise_sum(row, 0, m)
        mean[k] = np.float64(np.float32(np.float64(s) / np.float64(m)))
    return table.astype(np.float64), mean


def _contact_fields(height, r0, c0, inside, p_hertz, t, level, imprint, textured):  # pragma: no cover - compiled
    """The end of ``GelContactModel._normal_fields`` on the box, bit for bit: the imprint added
    to the height map inside the disc (``height`` (H, W), in place, clipped at 0; skipped
    where not ``textured``), the contact mask inside & (t >= level - 1e-4) (the disc alone where
    not ``textured``), the pressure carried there and its float32 sum as NumPy's ``sum``.
    Returns (mask (bool), pressure (float32), sum)."""
    hb, wb = inside.shape
    zero = np.float32(0.0)
    tol = np.float32(1e-4)
    mask = np.empty((hb, wb), np.bool_)
    pres = np.empty((hb, wb), np.float32)
    for i in range(hb):
        ins, mk, pr, ph = inside[i], mask[i], pres[i], p_hertz[i]  # (row slices, selects: vectorised)
        if textured:
            hr, im, tr, lr = height[r0 + i, c0 : c0 + wb], imprint[i], t[i], level[i]
            for j in range(wb):
                v = hr[j] + im[j]
                v = v if v > zero else zero  # noqa: FURB136 - as np.maximum
                hr[j] = v if ins[j] else hr[j]
                m = ins[j] and tr[j] >= lr[j] - tol
                mk[j] = m
                pr[j] = ph[j] if m else zero
        else:
            for j in range(wb):
                mk[j] = ins[j]
                pr[j] = ph[j] if ins[j] else zero
    total = np.float32(0.0) + _pairwise_sum(pres.reshape(-1), 0, hb * wb)
    return mask, pres, total


disc_box = _jit(_disc_box)
relief_inside = _jit(_relief_inside)
relief_table = _jit(_relief_table)
contact_fields = _jit(_contact_fields)
