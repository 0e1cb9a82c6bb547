"""Time of the applications' calls on shipped networks, networks loaded:
`recommend` (every size of one class for one body), `recommend_all`
(every size of every class on a bare person's surface; the goal is 30 s
beyond the registration) and `resize_mesh` (parse a clothed mesh, resize
both garments), with the work each does
counted (body skinnings, BVH builds). Runs against any checkout: where
the applications take no `session`, it times them as they are.

    python benches/apps.py [--repeats 20]
"""

from __future__ import annotations

import argparse
import inspect
import statistics
import time
from collections import Counter
from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

import numpy as np
import torch

from sizer import _core, body
from sizer.apps import recommend, resize_mesh
from sizer.body import lbs
from sizer.body import model as body_model
from sizer.geometry import closest


def _count(seen: Counter[str]) -> Callable[[], None]:
    """Count skinnings and BVH builds until the returned function is called."""
    skin = lbs.skin_body
    namespace, closest_namespace = vars(body_model), vars(closest)

    def counted_skin(*args: Any, **kwargs: Any) -> Any:
        seen["skinnings"] += 1
        return skin(*args, **kwargs)

    namespace["skin_body"] = counted_skin

    class Counting:
        def __getattr__(self, name: str) -> Any:
            real = getattr(_core, name)
            if name == "MeshBVH" or name.endswith("_batched"):

                def counted(*args: Any) -> Any:
                    seen["BVH builds"] += 1 if name == "MeshBVH" else len(args[0])
                    return real(*args)

                return counted
            return real

    closest_namespace["_core"] = Counting()

    def restore() -> None:
        namespace["skin_body"] = skin
        closest_namespace["_core"] = _core

    return restore


def _median_ms(run: Callable[[], object], repeats: int) -> float:
    run()  # loads the networks and templates
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        run()
        times.append(time.perf_counter() - started)
    return 1000 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    torch.set_num_threads(2)
    model = body.load()
    betas = model.sample_betas(1, seed=3)[0].numpy()
    with torch.no_grad():
        # A bare body is a registration too; what is timed is the same.
        clothed = model(betas=torch.as_tensor(betas)[None]).vertices[0].numpy()
    options: dict[str, Any] = {}
    if "session" in inspect.signature(recommend).parameters:
        from sizer.apps import Session

        options["session"] = Session(model)
    else:
        options["body"] = model
    calls: dict[str, Callable[[], object]] = {
        "recommend t-shirt (4 sizes)": lambda: recommend("t-shirt", betas, **options),
        "resize-mesh t-shirt + pants (S, XL)": lambda: resize_mesh(
            clothed, ["t-shirt", "pants"], ["S", "XL"], **options
        ),
    }
    import sizer.apps

    if hasattr(sizer.apps, "recommend_all"):
        # The bare body stands for a bare registration: its own surface.
        person = SimpleNamespace(
            vertices=clothed,
            betas=betas,
            pose=np.zeros((model.num_joints, 3)),
            body_residuals=np.zeros(1),
        )
        calls["recommend_all (10 classes, 4 sizes each)"] = lambda: sizer.apps.recommend_all(
            person, **options
        )
    print("| call | median (ms) | skinnings | BVH builds |")
    print("|---|---:|---:|---:|")
    for name, call in calls.items():
        milliseconds = _median_ms(call, args.repeats)
        seen: Counter[str] = Counter()
        restore = _count(seen)
        call()
        restore()
        print(f"| {name} | {milliseconds:.1f} | {seen['skinnings']} | {seen['BVH builds']} |")


if __name__ == "__main__":
    main()
