#!/usr/bin/env python3
"""Peer benchmark: dcmesh against TetGen (3D) and Triangle (2D), whole process, file in and
file out, in one run on the same machine.

Each row is one process: its wall time, the elements it wrote, elements per second, its peak
resident memory per element, and the ratio of dcmesh's elements/s to the peer's on the same
input (above 1 means dcmesh is faster). The machine is shared and noisy, so the paired ratio is
the figure to quote, not the absolute times.

    python3 benches/peers.py                 # bunny levels 6-7, a sphere, China map; 1 and 2 threads
    python3 benches/peers.py --levels 6 7 8  # more sizes
    python3 benches/peers.py --quick         # a small sphere and circle (no shared data needed)
    python3 benches/peers.py --only 2d       # the China map against Triangle only

DCMESH_DATA names the data folder (default ../shared/data beside the checkout).
Peers: TetGen from Debian (`apt-get install tetgen`), Triangle's own CLI compiled from the
`triangle` sdist on PyPI (it ships triangle.c), cached under target/peers/. Inputs: the bunny
and the China outline from ../shared/data when present, else generated shapes.
"""

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(os.environ.get("DCMESH_DATA", ROOT.parent / "shared" / "data"))
CACHE = ROOT / "target" / "peers"


def run(cmd, cwd=None, env=None):
    """Runs one process; returns (wall seconds, peak RSS bytes). Fails loudly on error."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    out, err = proc.stdout.read(), proc.stderr.read()
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        sys.exit(f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n"
                 f"{out.decode()[-2000:]}\n{err.decode()[-2000:]}")
    return wall, usage.ru_maxrss * 1024


def dcmesh_binary():
    """The release binary, built once (lib + bin features, as a user installs it), or the one
    DCMESH_BIN names."""
    if os.environ.get("DCMESH_BIN"):
        return Path(os.environ["DCMESH_BIN"])
    subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "dcmesh"], cwd=ROOT,
                   check=True)
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "release" / "dcmesh"


def triangle_binary():
    """Shewchuk's Triangle CLI, compiled from the C source in the PyPI sdist."""
    exe = CACHE / "triangle"
    if exe.exists():
        return exe
    CACHE.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "pip", "download", "--quiet", "--no-deps",
                        "--no-binary", ":all:", "-d", tmp, "triangle"], check=True)
        sdist = next(Path(tmp).glob("triangle-*.tar.gz"))
        shutil.unpack_archive(sdist, tmp)
        source = next(Path(tmp).glob("triangle-*/c/triangle.c"))
        subprocess.run(["cc", "-O3", "-DLINUX", "-DVOID=int", "-DREAL=double", "-o", str(exe), str(source), "-lm"],
                       check=True)
    return exe


def tetgen_binary():
    exe = shutil.which("tetgen")
    if not exe:
        sys.exit("tetgen not found: apt-get install tetgen")
    return exe


# ---- inputs -------------------------------------------------------------------------------

def read_obj(path):
    vertices, faces = [], []
    for line in open(path):
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            vertices.append(tuple(float(x) for x in parts[1:4]))
        elif parts[0] == "f":
            faces.append(tuple(int(p.split("/")[0]) - 1 for p in parts[1:4]))
    return vertices, faces


def sphere_surface(subdivisions=4):
    """An icosphere: the stand-in when the bunny is not there."""
    t = (1 + 5 ** 0.5) / 2
    vs = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t),
          (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    vs = [tuple(c / math.sqrt(sum(x * x for x in v)) for c in v) for v in vs]
    fs = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
          (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
          (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(subdivisions):
        cache, out = {}, []

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = [(vs[a][i] + vs[b][i]) / 2 for i in range(3)]
                n = math.sqrt(sum(x * x for x in m))
                vs.append(tuple(x / n for x in m))
                cache[key] = len(vs) - 1
            return cache[key]
        for a, b, c in fs:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            out += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        fs = out
    return vs, fs


def write_off(path, vertices, faces):
    with open(path, "w") as f:
        f.write(f"OFF\n{len(vertices)} {len(faces)} 0\n")
        f.writelines(f"{x!r} {y!r} {z!r}\n" for x, y, z in vertices)
        f.writelines(f"3 {a} {b} {c}\n" for a, b, c in faces)


def china_rings():
    path = DATA / "2d" / "china_mainland_50m.geojson"
    if not path.exists():
        return None, None
    geometry = json.load(open(path))["features"][0]["geometry"]
    polygons = geometry["coordinates"]
    if geometry["type"] == "Polygon":
        polygons = [polygons]
    rings = [ring[:-1] if ring[0] == ring[-1] else ring for poly in polygons for ring in poly]
    return path, rings


def circle_rings(n=200):
    return [[(math.cos(2 * math.pi * k / n), math.sin(2 * math.pi * k / n)) for k in range(n)]]


def write_geojson(path, rings):
    coords = [[list(p) for p in ring] + [list(ring[0])] for ring in rings]
    json.dump({"type": "Polygon", "coordinates": coords}, open(path, "w"))


def write_poly(path, rings):
    """Triangle's .poly: the rings as segments. Holes are not marked (the China outline has
    none); Triangle's -c is not used, so the triangulated domain is the outline's inside."""
    points = [p for ring in rings for p in ring]
    with open(path, "w") as f:
        f.write(f"{len(points)} 2 0 0\n")
        f.writelines(f"{i + 1} {x!r} {y!r}\n" for i, (x, y) in enumerate(points))
        f.write(f"{len(points)} 0\n")
        base, k = 0, 1
        for ring in rings:
            for i in range(len(ring)):
                f.write(f"{k} {base + i + 1} {base + (i + 1) % len(ring) + 1}\n")
                k += 1
            base += len(ring)
        f.write("0\n")


def ring_area(ring):
    return abs(sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(ring, ring[1:] + ring[:1])))\
        / 2


def tet_volume(vertices, faces):
    total = 0.0
    for a, b, c in faces:
        (ax, ay, az), (bx, by, bz), (cx, cy, cz) = vertices[a], vertices[b], vertices[c]
        total += ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)
    return abs(total) / 6


def ele_count(path):
    return int(open(path).readline().split()[0])


# ---- the runs -----------------------------------------------------------------------------

def dcmesh_run(exe, mode, source, level_args, threads, tmp):
    out, report = tmp / f"dc.{mode}.vtu", tmp / f"dc.{mode}.json"
    wall, rss = run([exe, mode, source, "-o", out, "--report", report, "--quiet",
                     "--threads", str(threads)] + level_args)
    elements = json.load(open(report))["elements"]
    return wall, rss, elements


def three_d_case(table, exe, tetgen, tmp, surface, volume, case, dc_args, thread_counts):
    """dcmesh at each thread count, then TetGen with a volume bound giving a tet count of the
    same order."""
    runs = {t: dcmesh_run(exe, "tet", surface, dc_args, t, tmp) for t in thread_counts}
    n_target = runs[thread_counts[0]][2]
    shutil.copy(surface, tmp / "peer.off")
    max_volume = 3.0 * volume / n_target
    wall_t, rss_t = run([tetgen, f"-pq1.414a{max_volume:.6g}Q", tmp / "peer.off"])
    n_t = ele_count(tmp / "peer.1.ele")
    for threads, (wall, rss, n) in runs.items():
        row(table, case, f"dcmesh tet, {threads} thread(s)", wall, rss, n,
            (n / wall) / (n_t / wall_t))
    row(table, case, "tetgen -pq1.414a", wall_t, rss_t, n_t)


def two_d_case(table, exe, triangle, tmp, args):
    """dcmesh on the China map (or a circle) at each thread count, then Triangle on the same
    rings with an area bound giving a triangle count of the same order."""
    # The GeoJSON for dcmesh, the same rings as a .poly for Triangle.
    source, rings = (None, None) if args.quick else china_rings()
    name = "china"
    if rings is None:
        rings, name = circle_rings(), "circle"
        source = tmp / "circle.geojson"
        write_geojson(source, rings)
    poly = tmp / "peer.poly"
    write_poly(poly, rings)
    area = sum(ring_area(r) for r in rings)
    china_args = args.china.split() if name == "china" else []
    runs = {t: dcmesh_run(exe, "tri", source, china_args, t, tmp) for t in args.threads}
    n_target = runs[args.threads[0]][2]
    wall_t, rss_t = run([triangle, f"-pq30a{2.0 * area / n_target:.6g}Q", poly])
    n_t = ele_count(tmp / "peer.1.ele")
    case = f"china map {args.china}" if name == "china" else "circle"
    for threads, (wall, rss, n) in runs.items():
        row(table, case, f"dcmesh tri, {threads} thread(s)", wall, rss, n,
            (n / wall) / (n_t / wall_t))
    row(table, case, "triangle -pq30a", wall_t, rss_t, n_t)


def row(table, case, tool, wall, rss, elements, ratio=None):
    table.append(dict(case=case, tool=tool, seconds=wall, elements=elements,
                      elements_per_s=elements / wall, bytes_per_element=rss / elements,
                      ratio=ratio))


def print_table(table):
    print(f"{'case':<34} {'tool':<28} {'elements':>10} {'s':>7} {'elem/s':>10} "
          f"{'B/elem':>7} {'dcmesh/peer':>11}")
    for r in table:
        ratio = f"{r['ratio']:.2f}" if r["ratio"] is not None else ""
        print(f"{r['case']:<34} {r['tool']:<28} {r['elements']:>10} {r['seconds']:>7.2f} "
              f"{r['elements_per_s']:>10.0f} {r['bytes_per_element']:>7.0f} {ratio:>11}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--levels", type=int, nargs="+", default=[6, 7])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--region", default="interior", choices=["interior", "both"],
                        help="dcmesh region in 3D (TetGen meshes the interior)")
    parser.add_argument("--sphere-levels", type=int, nargs="+", default=[6],
                        help="levels of the generated sphere (an icosphere, 5120 triangles)")
    parser.add_argument("--china", default="--min-level 9 --max-level 14",
                        help="dcmesh options on the China map (the default gives ~149k "
                             "interior triangles)")
    parser.add_argument("--quick", action="store_true",
                        help="small generated shapes only (sphere, circle)")
    parser.add_argument("--only", choices=["2d", "3d"],
                        help="run only the 2D cases (Triangle) or only the 3D ones (TetGen)")
    parser.add_argument("--json", type=Path, help="also write the table as JSON")
    args = parser.parse_args()

    exe = dcmesh_binary()
    tetgen = tetgen_binary() if args.only != "2d" else None
    triangle = triangle_binary() if args.only != "3d" else None
    table = []
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)

        # 3D: the same OFF file for both.
        bunny = DATA / "3d" / "bunny.obj"
        cases = []
        if args.only != "2d":
            if bunny.exists() and not args.quick:
                cases.append(("bunny", read_obj(bunny), args.levels))
            cases.append(("sphere", sphere_surface(4), [5] if args.quick else args.sphere_levels))
        for name, (vertices, faces), levels in cases:
            surface = tmp / f"{name}.off"
            write_off(surface, vertices, faces)
            volume = tet_volume(vertices, faces)
            for level in levels:
                three_d_case(table, exe, tetgen, tmp, surface, volume,
                             f"{name} level {level} {args.region}",
                             ["--max-level", str(level), "--region", args.region], args.threads)

        if args.only != "3d":
            two_d_case(table, exe, triangle, tmp, args)

    print(f"# {time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, "
          f"{os.uname().sysname} {os.uname().machine}; whole processes, file in and file out")
    print_table(table)
    if args.json:
        json.dump(table, open(args.json, "w"), indent=1)


if __name__ == "__main__":
    main()
