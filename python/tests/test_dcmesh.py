"""The Python module against the command line: the same input as numpy arrays and as a file
gives the same mesh and report, and bad input raises ValueError with the CLI's message.

The CLI is `target/release/dcmesh` (built by `cargo test --release`) or `$DCMESH_BIN`.
"""

import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

import dcmesh

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = pathlib.Path(os.environ.get("DCMESH_BIN", ROOT / "target" / "release" / "dcmesh"))

# Report keys that must agree exactly between the module and the CLI.
SAME_KEYS = ["dimension", "vertices", "elements", "interior_elements", "exterior_elements",
             "histogram", "target_deg", "outside_target", "valid", "problems",
             "extra_minimizers"]


def cli(*args):
    if not BIN.exists():
        pytest.fail(f"{BIN} is missing: run `cargo test --release` first or set DCMESH_BIN")
    return subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True)


def cli_report(tmp_path, command, input_path, *flags):
    report = tmp_path / "report.json"
    run = cli(command, input_path, "-o", tmp_path / "out.vtu", "--report", report, "--quiet",
              *flags)
    assert run.returncode == 0, run.stderr
    return json.loads(report.read_text())


def cli_error(command, input_path, *flags):
    run = cli(command, input_path, "-o", input_path.with_suffix(".vtu"), *flags)
    assert run.returncode != 0
    assert not input_path.with_suffix(".vtu").exists()
    return run.stderr.strip()


def circle(n=64, radius=1.0):
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([radius * np.cos(t), radius * np.sin(t)])


def icosphere(subdivisions=2):
    """A unit icosphere: vertices on the sphere, outward triangles."""
    p = (1.0 + 5.0 ** 0.5) / 2.0
    vertices = [(-1, p, 0), (1, p, 0), (-1, -p, 0), (1, -p, 0), (0, -1, p), (0, 1, p),
                (0, -1, -p), (0, 1, -p), (p, 0, -1), (p, 0, 1), (-p, 0, -1), (-p, 0, 1)]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
             (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
             (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    vertices = [np.array(v, dtype=float) / np.linalg.norm(v) for v in vertices]
    for _ in range(subdivisions):
        middle = {}

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in middle:
                m = vertices[a] + vertices[b]
                vertices.append(m / np.linalg.norm(m))
                middle[key] = len(vertices) - 1
            return middle[key]

        faces = [f for a, b, c in faces
                 for f in ((a, mid(a, b), mid(c, a)), (b, mid(b, c), mid(a, b)),
                           (c, mid(c, a), mid(b, c)), (mid(a, b), mid(b, c), mid(c, a)))]
    return np.array(vertices), np.array(faces)


def write_geojson(path, contours):
    rings = [[list(map(float, p)) for p in c] + [list(map(float, c[0]))] for c in contours]
    geometry = {"type": "Polygon", "coordinates": rings}
    path.write_text(json.dumps({"type": "Feature", "geometry": geometry, "properties": {}}))
    return path


def write_off(path, vertices, faces):
    lines = ["OFF", f"{len(vertices)} {len(faces)} 0"]
    lines += [" ".join(repr(float(x)) for x in v) for v in vertices]
    lines += ["3 " + " ".join(str(int(i)) for i in f) for f in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


def corner_angles(points, cells):
    """Degrees, three per triangle."""
    p = points[cells.astype(np.int64)]
    angles = []
    for i in range(3):
        u = p[:, (i + 1) % 3] - p[:, i]
        v = p[:, (i + 2) % 3] - p[:, i]
        cos = (u * v).sum(1) / np.linalg.norm(u, axis=1) / np.linalg.norm(v, axis=1)
        angles.append(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    return np.column_stack(angles)


def dihedral_angles(points, cells):
    """Degrees, six per tetrahedron: the angle between the two faces at each edge."""
    p = points[cells.astype(np.int64)]
    angles = []
    for a, b in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]:
        c, d = [k for k in range(4) if k not in (a, b)]
        e = p[:, b] - p[:, a]
        e /= np.linalg.norm(e, axis=1)[:, None]

        def off_edge(k):
            w = p[:, k] - p[:, a]
            w -= (w * e).sum(1)[:, None] * e
            return w / np.linalg.norm(w, axis=1)[:, None]

        cos = (off_edge(c) * off_edge(d)).sum(1)
        angles.append(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
    return np.column_stack(angles)


def signed_areas(points, cells):
    p = points[cells.astype(np.int64)]
    u, v = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    return 0.5 * (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])


def signed_volumes(points, cells):
    p = points[cells.astype(np.int64)]
    u, v, w = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]
    return np.einsum("ij,ij->i", u, np.cross(v, w)) / 6.0


def box_measure(points):
    """Area or volume of the points' bounding box: both regions together tile the root box."""
    return float(np.prod(np.ptp(points, axis=0)))


def assert_matches_cli(mesh, report, dim, angles):
    assert mesh.report["valid"], mesh.report["problems"]
    for key in SAME_KEYS:
        assert mesh.report[key] == report[key], key
    for key in ["angle_min_deg", "angle_max_deg"]:
        assert mesh.report[key] == pytest.approx(report[key], abs=1e-12), key
    nodes = dim + 1
    assert mesh.points.shape == (report["vertices"], dim)
    assert mesh.cells.shape == (report["elements"], nodes)
    assert mesh.tags.shape == (report["elements"],)
    assert int((mesh.tags == 1).sum()) == report["interior_elements"]
    assert int((mesh.tags == 2).sum()) == report["exterior_elements"]
    assert set(np.unique(mesh.tags)) <= {1, 2}
    assert mesh.cells.min() >= 0 and mesh.cells.max() < len(mesh.points)
    assert len(np.unique(mesh.cells)) == len(mesh.points), "every vertex is used"
    # The extremes the report gives are those of the arrays, computed independently here.
    assert angles.min() == pytest.approx(report["angle_min_deg"], abs=1e-6)
    assert angles.max() == pytest.approx(report["angle_max_deg"], abs=1e-6)
    # Boundary facets: the interface and the root box, counted per tag as the report says.
    assert mesh.facets.shape == (mesh.facet_tags.shape[0], dim)
    assert mesh.report["boundary_facets"] == report["boundary_facets"]
    groups = {g["name"]: g for g in report["boundary_facets"]}
    assert set(groups) == {"interface", "box"}
    for group in groups.values():
        assert int((mesh.facet_tags == group["tag"]).sum()) == group["count"] > 0
    assert mesh.facets.max() < len(mesh.points)


def assert_check_matches_cli(mesh, tmp_path):
    """dcmesh.check on the arrays reports what `dcmesh check` does on the CLI's output."""
    run = cli("check", tmp_path / "out.vtu", "--report", tmp_path / "check.json", "--quiet")
    assert run.returncode == 0, run.stderr
    expected = json.loads((tmp_path / "check.json").read_text())
    report = dcmesh.check(mesh.points, mesh.cells, mesh.tags)
    for key in SAME_KEYS[:-1]:
        assert report[key] == expected[key], key
    # The file holds the same float64 coordinates; the angles agree to round-off.
    for key in ["angle_min_deg", "angle_max_deg"]:
        assert report[key] == pytest.approx(expected[key], abs=1e-9), key


def test_circle_matches_the_cli(tmp_path):
    contour = circle()
    mesh = dcmesh.tri([contour], region="both", max_level=7)
    report = cli_report(tmp_path, "tri", write_geojson(tmp_path / "circle.geojson", [contour]),
                        "--region", "both", "--max-level", "7")
    assert_matches_cli(mesh, report, 2, corner_angles(mesh.points, mesh.cells))
    assert_check_matches_cli(mesh, tmp_path)
    areas = signed_areas(mesh.points, mesh.cells)
    assert (areas > 0).all(), "counter-clockwise triangles"
    # The mesh boundary stays within the Hausdorff distance of the input polygon, so the
    # interior area differs from the polygon's by at most perimeter times that distance.
    n = len(contour)
    polygon, perimeter = 0.5 * n * np.sin(2 * np.pi / n), 2 * n * np.sin(np.pi / n)
    distance = mesh.report["hausdorff_rel"] * np.linalg.norm(np.ptp(contour, axis=0))
    assert abs(areas[mesh.tags == 1].sum() - polygon) <= perimeter * distance
    assert areas.sum() == pytest.approx(box_measure(mesh.points), rel=1e-12)
    assert mesh.report["options"]["max_level"] == 7
    assert mesh.report["angle_min_deg"] >= 19.47 - 1e-9
    assert mesh.report["angle_max_deg"] <= 141.06 + 1e-9


def test_sphere_matches_the_cli(tmp_path):
    vertices, faces = icosphere()
    mesh = dcmesh.tet(vertices, faces, region="both", max_level=4)
    report = cli_report(tmp_path, "tet", write_off(tmp_path / "sphere.off", vertices, faces),
                        "--region", "both", "--max-level", "4")
    assert_matches_cli(mesh, report, 3, dihedral_angles(mesh.points, mesh.cells))
    assert_check_matches_cli(mesh, tmp_path)
    assert mesh.report["dihedral_min_deg"] == mesh.report["angle_min_deg"]
    volumes = signed_volumes(mesh.points, mesh.cells)
    assert (volumes > 0).all(), "positively oriented tetrahedra"
    # As in 2D: the interior volume is the input polyhedron's within area times distance.
    corners = vertices[faces]
    polyhedron = np.einsum("ij,ij->i", corners[:, 0],
                           np.cross(corners[:, 1], corners[:, 2])).sum() / 6.0
    area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0],
                                         corners[:, 2] - corners[:, 0]), axis=1).sum()
    distance = mesh.report["hausdorff_rel"] * np.linalg.norm(np.ptp(vertices, axis=0))
    assert abs(volumes[mesh.tags == 1].sum() - polyhedron) <= area * distance
    assert volumes.sum() == pytest.approx(box_measure(mesh.points), rel=1e-12)


def test_size_box_and_nested_regions_match_the_cli(tmp_path):
    """max_size, min_size, box and regions do what --max-size, --min-size, --box and --regions
    do: the same mesh, every edge at most max_size long, one tag per nested region."""
    rings = [circle(), circle(radius=0.5)[::-1]]
    keywords = dict(region="both", regions="nested", max_size=0.25, min_size=0.01,
                    box=[-2.1, -1.9, 2.3, 2.5], max_level=7)
    mesh = dcmesh.tri(rings, **keywords)
    report = cli_report(tmp_path, "tri", write_geojson(tmp_path / "annulus.geojson", rings),
                        "--region", "both", "--regions", "nested", "--max-size", "0.25",
                        "--min-size", "0.01", "--box=-2.1,-1.9,2.3,2.5", "--max-level", "7")
    for key in SAME_KEYS:
        assert mesh.report[key] == report[key], key
    for ours, theirs in zip(mesh.report["regions"], report["regions"], strict=True):
        assert ours == {**theirs, "area": pytest.approx(theirs["area"], rel=1e-12)}
    assert mesh.report["valid"], mesh.report["problems"]
    assert mesh.points.min(axis=0) == pytest.approx([-2.1, -1.9])
    assert mesh.points.max(axis=0) == pytest.approx([2.3, 2.5])
    edges = mesh.points[mesh.cells] - mesh.points[np.roll(mesh.cells, 1, axis=1)]
    assert np.linalg.norm(edges, axis=2).max() <= 0.25 + 1e-12
    # The annulus, the disc inside it and the outside are three regions, not two.
    assert len(np.unique(mesh.tags)) == 3
    assert sorted(r["elements"] for r in report["regions"]) == \
        sorted(int((mesh.tags == t).sum()) for t in np.unique(mesh.tags))


def test_a_box_that_misses_the_input_is_refused_like_the_cli(tmp_path):
    path = write_geojson(tmp_path / "circle.geojson", [circle()])
    with pytest.raises(ValueError) as error:
        dcmesh.tri(circle(), box=[0.0, 0.0, 3.0, 3.0])
    assert "does not contain the input" in str(error.value)
    assert cli_error("tri", path, "--box=0,0,3,3") == f"dcmesh: error: {error.value}"
    with pytest.raises(ValueError, match="box takes 6 numbers"):
        dcmesh.tet(*icosphere(0), box=[0.0, 0.0, 3.0, 3.0])


def test_interior_is_the_default_region():
    mesh = dcmesh.tri(circle(), max_level=6)
    assert set(np.unique(mesh.tags)) == {1}
    assert mesh.report["exterior_elements"] == 0
    assert mesh.report["valid"]


def test_check_finds_an_inverted_triangle():
    points = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    good = dcmesh.check(points, [[0, 1, 2], [1, 3, 2]])
    assert good["valid"] and good["elements"] == 2 and good["vertices"] == 4
    assert good["angle_min_deg"] == pytest.approx(45.0) and good["angle_max_deg"] == pytest.approx(90.0)
    bad = dcmesh.check(points, [[0, 1, 2], [1, 2, 3]])
    assert not bad["valid"] and bad["problems"]
    with pytest.raises(ValueError, match="refers to vertex 4"):
        dcmesh.check(points, [[0, 1, 4]])
    with pytest.raises(ValueError, match="one value per cell"):
        dcmesh.check(points, [[0, 1, 2]], tags=[1, 2])


def test_self_intersecting_polygon_is_repaired_or_refused_like_the_cli(tmp_path):
    bowtie = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
    repaired = dcmesh.tri([bowtie])
    assert repaired.report["valid"] and repaired.report["interior_elements"] > 0
    with pytest.raises(ValueError) as error:
        dcmesh.tri([bowtie], no_repair=True)
    path = write_geojson(tmp_path / "bowtie.geojson", [bowtie])
    assert cli_error("tri", path, "--no-repair") == f"dcmesh: error: {path}: {error.value}"


def test_open_surface_is_refused_like_the_cli(tmp_path):
    vertices, faces = icosphere(1)
    faces = faces[1:]
    with pytest.raises(ValueError) as error:
        dcmesh.tet(vertices, faces)
    path = write_off(tmp_path / "open.off", vertices, faces)
    assert cli_error("tet", path) == f"dcmesh: error: {path}: {error.value}"


def test_bad_options_are_refused_like_the_cli(tmp_path):
    path = write_geojson(tmp_path / "circle.geojson", [circle()])
    with pytest.raises(ValueError) as error:
        dcmesh.tri(circle(), max_level=40)
    assert cli_error("tri", path, "--max-level", "40") == f"dcmesh: error: {error.value}"
    with pytest.raises(ValueError) as error:
        dcmesh.tri(circle(), min_level=8, max_level=5)
    assert cli_error("tri", path, "--max-level", "5", "--min-level", "8") == \
        f"dcmesh: error: {error.value}"


@pytest.mark.parametrize("call, words", [
    (lambda: dcmesh.tri(circle(), maxlevel=3), "unknown option 'maxlevel'"),
    (lambda: dcmesh.tri(circle(), region="inside"), "unknown region 'inside'"),
    (lambda: dcmesh.tri(circle(), max_level="deep"), "max_level must be"),
    (lambda: dcmesh.tri(np.zeros((5, 3))), "contour 0 must be an array of shape (n, 2)"),
    (lambda: dcmesh.tri([[0.0, 0.0], [1.0, 0.0], [np.nan, 1.0]]), "not a finite number"),
    (lambda: dcmesh.tet(*icosphere(0), tolerance=2.0), "tolerance 2 must be a number in (0, 1)"),
    (lambda: dcmesh.tet(icosphere(0)[0], icosphere(0)[1] - 1), "refers to vertex -1"),
    (lambda: dcmesh.tet(icosphere(0)[0], icosphere(0)[1] + 1), "refers to vertex 12"),
    (lambda: dcmesh.tet(icosphere(0)[0][:, :2], icosphere(0)[1]), "vertices must be"),
    (lambda: dcmesh.tet(np.zeros((0, 3)), np.zeros((0, 3))), "the surface is empty"),
])
def test_bad_input_raises_value_error(call, words):
    with pytest.raises(ValueError) as error:
        call()
    assert words in str(error.value)
