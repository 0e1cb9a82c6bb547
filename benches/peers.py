"""Our kernels side by side with the libraries people use today.

Runs every contender of a workload in turn, `--repeats` rounds (interleaved,
so drift in machine speed hits all alike), and prints the median time of
each and its ratio to ours as a Markdown table. The workloads (the README's table):
an SMPL-sized body surrogate (6,890 v / 13,776 f), 7,000 queries 0-30 mm off
its surface, 64 such pairs, gather-sum at m = 7,000, n = 6,890, K = 50, and a
300k-vertex OBJ. A peer that is not installed is skipped with a note.

    make bench            # installs the peers, then runs this
    python benches/peers.py --repeats 15
"""

from __future__ import annotations

import argparse
import importlib
import os
import statistics
import tempfile
import time
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

import sizer
from sizer import geometry
from sizer.geometry import body_like, points_near_surface


@dataclass
class Workload:
    name: str
    ours: Callable[[], Any]
    peers: dict[str, Callable[[], Any]] = field(default_factory=dict)
    # Peers too slow to repeat as often as the rest run this many rounds.
    slow: dict[str, int] = field(default_factory=dict)


def optional(module: str) -> Any | None:
    try:
        return importlib.import_module(module)
    except ImportError as error:
        print(f"note: {module} is not available ({error}); skipped")
        return None


o3d = optional("open3d")
igl = optional("igl")
pcu = optional("point_cloud_utils")
trimesh = optional("trimesh")
scipy_spatial = optional("scipy.spatial")


def closest_point_workloads(batch: int) -> list[Workload]:
    vertices, faces = body_like()
    queries = points_near_surface(vertices, faces, 7000, seed=1)
    single = Workload(
        "closest point, 7k queries incl. build",
        lambda: sizer.closest_points(vertices, faces, queries),
    )
    bodies = np.stack([body_like(seed=b)[0] for b in range(batch)])
    batch_queries = np.stack(
        [points_near_surface(bodies[b], faces, 7000, seed=b) for b in range(batch)]
    )
    batched = Workload(
        f"closest point, {batch} pairs ({batch * 7000 // 1000}k queries)",
        lambda: sizer.closest_points(bodies, faces, batch_queries),
    )
    if o3d is not None:

        def open3d_closest(v: np.ndarray, q: np.ndarray) -> Any:
            scene = o3d.t.geometry.RaycastingScene()
            scene.add_triangles(o3d.core.Tensor(v), o3d.core.Tensor(faces.astype(np.uint32)))
            return scene.compute_closest_points(o3d.core.Tensor(q))["points"].numpy()

        single.peers["open3d RaycastingScene"] = lambda: open3d_closest(vertices, queries)
        batched.peers["open3d RaycastingScene"] = lambda: [
            open3d_closest(bodies[b], batch_queries[b]) for b in range(batch)
        ]
    if igl is not None:
        single.peers["libigl"] = lambda: igl.point_mesh_squared_distance(queries, vertices, faces)
        batched.peers["libigl"] = lambda: [
            igl.point_mesh_squared_distance(batch_queries[b], bodies[b], faces)
            for b in range(batch)
        ]
    if pcu is not None:
        single.peers["point-cloud-utils"] = lambda: pcu.closest_points_on_mesh(
            queries, vertices, faces
        )
        batched.peers["point-cloud-utils"] = lambda: [
            pcu.closest_points_on_mesh(batch_queries[b], bodies[b], faces) for b in range(batch)
        ]
    if trimesh is not None:

        def trimesh_closest(v: np.ndarray, q: np.ndarray) -> Any:
            return trimesh.proximity.closest_point(trimesh.Trimesh(v, faces, process=False), q)

        single.peers["trimesh"] = lambda: trimesh_closest(vertices, queries)
        single.slow["trimesh"] = 3
        batched.peers["trimesh"] = lambda: [
            trimesh_closest(bodies[b], batch_queries[b]) for b in range(batch)
        ]
        batched.slow["trimesh"] = 1
    if scipy_spatial is not None:
        # Nearest *vertex*, not nearest surface point: a lower bound on what a
        # KD-tree answer costs, not the same answer.
        single.peers["scipy cKDTree (nearest vertex only)"] = lambda: scipy_spatial.cKDTree(
            vertices
        ).query(queries)
    return [single, batched]


def gather_workload(batch: int, indices: np.ndarray, n: int, seed: int = 0) -> Workload:
    rows, k = indices.shape
    rng = np.random.default_rng(seed)
    weights = rng.random((batch, rows, k), dtype=np.float32)
    sources = rng.random((batch, n, 3), dtype=np.float32)
    weights_t, sources_t = torch.from_numpy(weights), torch.from_numpy(sources)
    indices_t = torch.from_numpy(indices).long()
    workload = Workload(
        f"gather-sum forward, B={batch}", lambda: geometry.gather_sum(weights, indices, sources)
    )
    # Block-diagonal CSR (B m, B n) times stacked sources (B n, 3).
    crow = torch.arange(0, batch * rows * k + 1, k, dtype=torch.int64)
    columns = (indices_t[None] + n * torch.arange(batch)[:, None, None]).reshape(-1)

    def torch_csr() -> torch.Tensor:
        matrix = torch.sparse_csr_tensor(
            crow, columns, weights_t.reshape(-1), size=(batch * rows, batch * n)
        )
        return (matrix @ sources_t.reshape(batch * n, 3)).reshape(batch, rows, 3)

    def torch_gather() -> torch.Tensor:
        return (weights_t.unsqueeze(-1) * sources_t[:, indices_t]).sum(2)

    workload.peers["torch CSR"] = torch_csr
    workload.peers["torch gather"] = torch_gather
    workload.peers["numpy"] = lambda: np.einsum("bik,bikc->bic", weights, sources[:, indices])
    return workload


def gather_workloads(batches: list[int]) -> list[Workload]:
    rows, k, n = 7000, 50, 6890
    indices = np.random.default_rng(0).integers(0, n, (rows, k)).astype(np.int32)
    return [gather_workload(batch, indices, n) for batch in batches]


def area_workload(batch: int) -> Workload:
    vertices, faces = body_like()
    bodies = np.stack([vertices * (1 + 0.01 * b) for b in range(batch)]).astype(np.float32)
    bodies_t, faces_t = torch.from_numpy(bodies), torch.from_numpy(faces).long()
    workload = Workload(
        f"surface area, {batch} x {len(faces):,} faces",
        lambda: geometry.surface_area(bodies, faces),
    )

    def torch_area() -> Any:
        corners = bodies_t[:, faces_t]  # (B, F, 3, 3)
        cross = torch.linalg.cross(
            corners[:, :, 1] - corners[:, :, 0], corners[:, :, 2] - corners[:, :, 0]
        )
        return 0.5 * cross.norm(dim=-1).sum(-1)

    workload.peers["torch"] = torch_area
    if trimesh is not None:
        workload.peers["trimesh loop"] = lambda: [
            trimesh.Trimesh(b, faces, process=False).area for b in bodies
        ]
    return workload


def obj_workloads(directory: Path) -> list[Workload]:
    vertices, faces = body_like(548, 548)  # 300,306 vertices, 600,608 faces
    path = directory / "scan.obj"
    sizer.save_mesh(path, vertices, faces)
    read = Workload(
        f"OBJ read, {len(vertices) // 1000}k-vertex scan", lambda: sizer.load_mesh(path)
    )

    def loadtxt() -> Any:
        with open(path) as lines:
            v = np.loadtxt(
                (line for line in lines if line.startswith("v ")),
                usecols=(1, 2, 3),
                dtype=np.float32,
            )
        with open(path) as lines:
            f = np.loadtxt(
                (line for line in lines if line.startswith("f ")), usecols=(1, 2, 3), dtype=np.int32
            )
        return v, f - 1

    read.peers["np.loadtxt"] = loadtxt
    if trimesh is not None:
        read.peers["trimesh"] = lambda: trimesh.load(path, process=False, maintain_order=True)
    if o3d is not None:
        read.peers["open3d"] = lambda: o3d.io.read_triangle_mesh(str(path))
    if igl is not None:
        read.peers["libigl"] = lambda: igl.read_triangle_mesh(str(path))
    write = Workload(
        f"OBJ write, {len(vertices) // 1000}k vertices",
        lambda: sizer.save_mesh(directory / "ours.obj", vertices, faces),
    )
    if igl is not None:
        write.peers["libigl"] = lambda: igl.write_triangle_mesh(
            str(directory / "igl.obj"), vertices.astype(np.float64), faces
        )
    if trimesh is not None:
        write.peers["trimesh"] = lambda: trimesh.Trimesh(vertices, faces, process=False).export(
            directory / "trimesh.obj"
        )
    if o3d is not None:

        def open3d_write() -> Any:
            mesh = o3d.geometry.TriangleMesh(
                o3d.utility.Vector3dVector(vertices.astype(np.float64)),
                o3d.utility.Vector3iVector(faces),
            )
            return o3d.io.write_triangle_mesh(
                str(directory / "o3d.obj"),
                mesh,
                write_vertex_normals=False,
                write_vertex_colors=False,
                write_triangle_uvs=False,
            )

        write.peers["open3d"] = open3d_write
    return [read, write]


def memory_bandwidth() -> float:
    """Read bandwidth in bytes/s with both cores streaming a 512 MB array."""
    data = np.ones(128 * 1024 * 1024, dtype=np.float32)
    halves = np.array_split(data, os.cpu_count() or 1)
    times = []
    with ThreadPoolExecutor(len(halves)) as pool:
        for _ in range(5):
            start = time.perf_counter()
            list(pool.map(np.sum, halves))
            times.append(time.perf_counter() - start)
    return data.nbytes / min(times)


def measure(workload: Workload, repeats: int, cold: bool) -> dict[str, float]:
    """Median seconds per contender over `repeats` interleaved rounds.

    Unless `cold`, each timed call directly follows an untimed call of the
    same contender, so every library runs with its worker threads awake and
    its caches filled, as in a loop that calls it repeatedly. (On these
    virtual machines a thread pool that has gone idle for a few milliseconds
    takes ~2 ms to wake, which would otherwise swamp kernels of this size.)
    """
    contenders = {"sizer": workload.ours, **workload.peers}
    for run in contenders.values():  # lazy initialisation, first-touch pages
        run()
    times: dict[str, list[float]] = {name: [] for name in contenders}
    for round_index in range(repeats):
        for name, run in contenders.items():
            if round_index >= workload.slow.get(name, repeats):
                continue
            if not cold and name not in workload.slow:
                run()
            start = time.perf_counter()
            run()
            times[name].append(time.perf_counter() - start)
    return {name: statistics.median(values) for name, values in times.items()}


def format_time(seconds: float) -> str:
    return f"{seconds * 1e3:.1f} ms" if seconds < 1 else f"{seconds:.2f} s"


def main() -> None:
    warnings.filterwarnings("ignore", message="Sparse CSR tensor support is in beta")
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeats", type=int, default=11)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--only", default="", help="run the workloads whose name contains this")
    parser.add_argument(
        "--cold", action="store_true", help="time calls after other libraries ran (no warm-up call)"
    )
    args = parser.parse_args()
    torch.set_num_threads(os.cpu_count() or 1)
    print(
        f"sizer {sizer.__version__}, {sizer._core.num_threads()} threads, "
        f"torch {torch.__version__}, {os.cpu_count()} cores"
    )
    with tempfile.TemporaryDirectory() as scratch:
        workloads = [
            *closest_point_workloads(args.batch),
            *gather_workloads([8, args.batch]),
            area_workload(args.batch),
            *obj_workloads(Path(scratch)),
        ]
        print()
        print("| workload | sizer | best peer | speed-up | all peers |")
        print("|---|---|---|---|---|")
        results = {}
        for workload in workloads:
            if args.only not in workload.name:
                continue
            medians = measure(workload, args.repeats, args.cold)
            results[workload.name] = dict(medians)
            ours = medians.pop("sizer")
            fair = {k: v for k, v in medians.items() if "only" not in k}
            best = min(fair, key=fair.__getitem__) if fair else None
            others = ", ".join(
                f"{name} {format_time(t)} ({t / ours:.1f}x)"
                for name, t in sorted(medians.items(), key=lambda item: item[1])
            )
            best_text = f"{best} {format_time(fair[best])}" if best else "-"
            ratio = f"{fair[best] / ours:.2f}x" if best else "-"
            print(
                f"| {workload.name} | {format_time(ours)} | {best_text} | {ratio} | {others} |",
                flush=True,
            )
    bandwidth = memory_bandwidth()
    for batch in (8, args.batch):
        if f"gather-sum forward, B={batch}" not in results:
            continue
        rows, k, n = 7000, 50, 6890
        moved = batch * rows * k * 4 + rows * k * 4 + batch * n * 12 + batch * rows * 12
        floor = moved / bandwidth
        ours = results[f"gather-sum forward, B={batch}"]["sizer"]
        print(
            f"\ngather-sum B={batch}: {moved / 1e6:.0f} MB moved; memory floor "
            f"{format_time(floor)} at {bandwidth / 1e9:.1f} GB/s; ours is {ours / floor:.2f}x it"
        )


if __name__ == "__main__":
    main()
