"""Two squares sharing an edge (issue 11 item 3): the CLI writes `.msh`, meshio and the Gmsh
API read the groups back: one cell group per square and `exterior`, one boundary group per
free outline, `interface_1_2` on the shared edge only, and `box`; counts match the report.
Run by .ci/run with the other tests in tests/python."""

import json
import os
import subprocess
from pathlib import Path

import meshio
import numpy as np
import pytest
from test_formats import physical_groups

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("DCMESH_BIN", ROOT / "target" / "release" / "dcmesh"))

SQUARES = ('<svg xmlns="http://www.w3.org/2000/svg">'
           '<path d="M 0 0 L 10 0 L 10 10 L 0 10 Z"/>'
           '<path d="M 10 0 L 20 0 L 20 10 L 10 10 Z"/></svg>')


@pytest.fixture(scope="module", params=[(), ("--no-repair",)], ids=["default", "no-repair"])
def squares(tmp_path_factory, request):
    tmp = tmp_path_factory.mktemp("squares")
    svg = tmp / "squares.svg"
    svg.write_text(SQUARES)
    out, report = tmp / "squares.msh", tmp / "report.json"
    done = subprocess.run([str(BIN), "tri", svg, "-o", out, "--region", "both", "--max-level",
                           "6", "--report", report, "--quiet", *request.param],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "repaired" not in done.stderr, done.stderr
    return out, json.loads(report.read_text())


def test_meshio_reads_the_groups_of_touching_squares(squares):
    path, report = squares
    mesh = meshio.read(path, file_format="gmsh")
    groups = {name: tuple(int(x) for x in v) for name, v in mesh.field_data.items()}
    assert groups == {"region_1": (1, 2), "exterior": (2, 2), "region_2": (3, 2),
                      "interface_1": (1, 1), "interface_2": (2, 1), "interface_1_2": (3, 1),
                      "box": (4, 1)}, groups
    regions = {r["name"]: r for r in report["regions"]}
    assert abs(regions["region_1"]["area"] - 100) < 1e-9
    assert abs(regions["region_2"]["area"] - 100) < 1e-9
    # Cells per region and facets per boundary group as the report counts them.
    cells, lines = {}, {}
    for block, tags in zip(mesh.cells, mesh.cell_data["gmsh:physical"]):
        target = cells if block.type == "triangle" else lines
        for tag, n in zip(*np.unique(tags, return_counts=True)):
            target[int(tag)] = target.get(int(tag), 0) + int(n)
    assert cells == {r["tag"]: r["elements"] for r in report["regions"]}
    assert lines == {g["tag"]: g["count"] for g in report["boundary_facets"]}
    # The shared edge (x = 10: the only lines with both ends there), and nothing else, is
    # interface_1_2, and its lines cover it.
    length = 0.0
    for block, tags in zip(mesh.cells, mesh.cell_data["gmsh:physical"]):
        if block.type != "line":
            continue
        ends = mesh.points[block.data][:, :, :2]
        on_shared = np.all(ends[:, :, 0] == 10, axis=1)
        assert np.array_equal(on_shared, tags == groups["interface_1_2"][0])
        length += np.abs(ends[on_shared, 0, 1] - ends[on_shared, 1, 1]).sum()
    assert abs(length - 10) < 1e-9


def test_gmsh_finds_the_touching_groups(squares):
    gmsh = pytest.importorskip("gmsh")
    path, report = squares
    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(path))
        groups, counts = physical_groups(gmsh)
        assert set(groups) == {"region_1", "region_2", "exterior", "interface_1",
                               "interface_2", "interface_1_2", "box"}
        expected = {r["name"]: r["elements"] for r in report["regions"]}
        expected.update({g["name"]: g["count"] for g in report["boundary_facets"]})
        assert counts == expected
    finally:
        gmsh.finalize()
