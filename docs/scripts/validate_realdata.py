"""Marker detection and tracking on two real GelSight frames (FOTS, see shared/realdata/README.md).

Detection: detected centroids vs the CSV's reference position + displacement, every marker.
Tracking: frame 0 warped by known smooth displacement fields, tracked, error vs the field.
Run: .venv/bin/python docs/scripts/validate_realdata.py [REALDATA_DIR]
"""
"""Validate aerotact.perception.markers on the two real GelSight frames (not part of the repo)."""
import sys
import numpy as np, cv2
from scipy.spatial import cKDTree
from aerotact.perception.markers import detect_markers, MarkerTracker, MarkerSource

# The two real frames live outside the repository (not shipped); give their folder.
_ROOT = sys.argv[1] if len(sys.argv) > 1 else str(__import__("pathlib").Path(__file__).resolve().parents[3] / "shared" / "realdata")
D = _ROOT + "/fots_gelsight_marker_calib_%d"
for k in (0, 1):
    img = cv2.imread(D % k + ".png")  # BGR
    csv = np.loadtxt(D % k + ".csv", delimiter=",", skiprows=1)
    truth = csv[:, :2] + csv[:, 2:]
    g = detect_markers(img, 39, color_order="bgr")
    d, j = cKDTree(g.positions_px).query(truth)
    found = d < 0.4 * g.spacing_px
    print(f"frame {k}: blobs={g.n_blobs} on grid={g.n_markers} (cut by border {g.cut_by_border.sum()}) "
          f"spacing={g.spacing_px:.2f}px angle={np.degrees(g.angle_rad):.2f}deg "
          f"rows x cols={g.grid_index.max(0)+1}")
    cut = g.cut_by_border[j]
    off = np.median(g.positions_px[j[found & ~cut]] - truth[found & ~cut], axis=0)
    dc = np.linalg.norm(g.positions_px[j] - off - truth, axis=1)
    m = found & ~cut
    print(f"   CSV markers found {found.sum()}/99 ({(found & cut).sum()} of them cut by the border); "
          f"extra detections (cut markers not in the CSV) {g.n_markers - len(set(j[found]))}")
    print(f"   whole markers ({m.sum()}): error median {np.median(d[m]):.3f} px, max {d[m].max():.3f} px, "
          f"90th pct {np.percentile(d[m], 90):.3f}")
    print(f"   constant offset detected-CSV {off.round(3).tolist()} px (CSV integer convention); after "
          f"removing it: median {np.median(dc[m]):.3f} px, max {dc[m].max():.3f} px")
    print(f"   cut-by-border markers: error median {np.median(d[found & cut]):.3f} px, max {d[found & cut].max():.3f} px")
    wi = np.argsort(-d * m)[:3]
    print("   worst whole (CSV x,y -> err):", [(truth[i].tolist(), round(float(d[i]), 2)) for i in wi])

# synthetic warp of frame 0 with a known smooth field (backward map), track frame0 -> warped
img0 = cv2.imread(D % 0 + ".png")
h, w = img0.shape[:2]
yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
def field(x, y, amp):
    # translation + radial spread about the centre + swirl, peak ~amp px
    cx, cy = 0.5 * (w - 1), 0.5 * (h - 1)
    rx, ry = (x - cx) / 100.0, (y - cy) / 100.0
    g = np.exp(-(rx**2 + ry**2))
    u = amp * (0.55 + 0.35 * rx * g - 0.25 * ry * g)
    v = amp * (-0.3 + 0.35 * ry * g + 0.25 * rx * g)
    return u, v
tr = MarkerTracker(img0, 39, color_order="bgr")
ref = tr.reference_px
allerr = []
for amp in (2.5, 5.0, 7.5, 10.0, 12.5, 15.0):
    # forward field at the destination is found by fixed-point inversion for remap
    mx, my = xx.copy(), yy.copy()
    for _ in range(30):
        u, v = field(mx, my, amp)
        mx, my = xx - u, yy - v
    warped = cv2.remap(img0, mx.astype(np.float32), my.astype(np.float32), cv2.INTER_LINEAR,
                       borderMode=cv2.BORDER_REFLECT)
    u, v = field(ref[:, 0], ref[:, 1], amp)
    true = np.column_stack([u, v])
    f = tr.update(warped)
    e = np.linalg.norm(f.displacement_px - true, axis=1)
    # also a cold start (no warm start) straight to this amplitude
    cold = MarkerTracker(img0, 39, color_order="bgr", grid=tr.grid).update(warped)
    ec = np.linalg.norm(cold.displacement_px - true, axis=1)
    allerr.append(e)
    print(f"warp peak |d|={np.linalg.norm(true,axis=1).max():5.2f}px: sequential median err {np.median(e):.3f} "
          f"max {e.max():.3f} px, sources {np.bincount(f.source, minlength=4).tolist()}; "
          f"cold-start median {np.median(ec):.3f} max {ec.max():.3f}")
print("overall sequential median error %.3f px" % np.median(np.concatenate(allerr)))
