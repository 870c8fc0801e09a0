"""Oracles for the network tests: the shared data, and expected trees computed from
the raw files with the vtk package and NumPy directly (never through catsim's readers,
tree or projection code). Imported by the test modules (not a test module itself).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

# vtk is in the test extra (pip install catsim[test]): a missing vtk fails, never skips.
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

NETWORKS = Path(__file__).parent / "data" / "networks"
MALFORMED = NETWORKS / "malformed"


def shared_data() -> Path:
    """``<repo>/../shared/data`` (CI), else ``/work/shared/data``; fail loudly if neither."""
    for candidate in (
        Path(__file__).resolve().parents[2] / "shared" / "data",
        Path("/work/shared/data"),
    ):
        if candidate.is_dir():
            return candidate
    pytest.fail("the shared test data (../shared/data beside the repository) is missing")


AORTA = shared_data() / "vmtk-aorta" / "aorta-centerline.vtp"
ARCH = shared_data() / "steve-aortic-arch"


def vtk_lines_mm(path: Path) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Lines and radii of a .vtp, read with vtk directly (mm, float64)."""
    reader = vtkXMLPolyDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    data = reader.GetOutput()
    xyz = vtk_to_numpy(data.GetPoints().GetData()).astype(np.float64)
    rad = vtk_to_numpy(data.GetPointData().GetArray("MaximumInscribedSphereRadius")).astype(float)
    lines, radii = [], []
    for c in range(data.GetNumberOfCells()):
        ids = data.GetCell(c).GetPointIds()
        index = [ids.GetId(k) for k in range(ids.GetNumberOfIds())]
        lines.append(xyz[index])
        radii.append(rad[index])
    return lines, radii


def polyline_length(p: np.ndarray) -> float:
    return float(np.sum(np.sqrt(np.sum(np.diff(p, axis=0) ** 2, axis=1))))


def write_vmtk_csv(path: Path, lines, radii, *, line_ids=None, delimiter=",", header=None) -> None:
    names = header or ["X", "Y", "Z", "MaximumInscribedSphereRadius"]
    rows = [delimiter.join((["line_id"] if line_ids else []) + names)]
    for k, (line, rad) in enumerate(zip(lines, radii, strict=True)):
        for p, r in zip(line, rad, strict=True):
            values = [repr(float(v)) for v in (*p, r)]
            rows.append(delimiter.join(([line_ids[k]] if line_ids else []) + values))
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")


def nearest_on_polyline(a: np.ndarray, q: np.ndarray) -> tuple[float, int, float]:
    """Brute force over every segment: (distance, segment, t)."""
    best = (np.inf, 0, 0.0)
    for s in range(len(a) - 1):
        d = a[s + 1] - a[s]
        dd = float(d @ d)
        t = 0.0 if dd == 0.0 else min(1.0, max(0.0, float((q - a[s]) @ d) / dd))
        dist = float(np.linalg.norm(a[s] + t * d - q))
        if dist < best[0]:
            best = (dist, s, t)
    return best


def expected_second_branch(a, ra, b, rb):
    """The rule of method.md section 8, written out: b shares a's vertices until it leaves a."""
    for i in range(len(b)):
        dist, s, t = nearest_on_polyline(a, b[i])
        tol = 0.5 * min(rb[i], ra[s] + t * (ra[s + 1] - ra[s]))
        if dist > tol:
            _, s_prev, t_prev = nearest_on_polyline(a, b[i - 1])
            j = s_prev + (1 if t_prev >= 1.0 - 1e-9 else 0)
            return np.vstack([a[: j + 1], b[i:]]), np.concatenate([ra[: j + 1], rb[i:]]), j
    raise AssertionError("b never leaves a")
