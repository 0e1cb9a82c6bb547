"""The application commands of `sizer`: register, measure, parse, resize,
resize-mesh, recommend and demo (registered on the main parser by
`add_commands`). Handlers import the applications when they run."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from sizer._argtypes import finite_float, integer
from sizer.sizes import SIZES

__all__ = ["add_commands"]


def _registered_mesh(path: Path, body: Any, out: Path | None = None) -> Any:
    """The mesh at `path` as a registration to `body`: as it is when it has
    the body's vertex count and lies in the body frame, else a raw scan
    registered first (its registration files written to OUT/registration
    when `out` is given)."""
    import numpy as np

    from sizer import io
    from sizer.apps.register import write_registration
    from sizer.registration import register
    from sizer.registration.person import registration_problem

    mesh = io.load_mesh(path)
    if len(mesh.vertices) == body.num_vertices:
        if not np.all(np.isfinite(mesh.vertices)):
            raise ValueError(f"{path}: vertices contain NaN or infinity")
        problem = registration_problem(mesh.vertices, body)
        if problem is None:
            return mesh.vertices
        why = f"the body's vertex count but {problem}"
    else:
        why = f"{len(mesh.vertices)} vertices, not the body's {body.num_vertices}"
    faces = mesh.faces if len(mesh.faces) else None
    registration = register(mesh.vertices, faces, body, progress=True)
    where = ""
    if out is not None:
        write_registration(out / "registration", registration, mesh.vertices, faces, body)
        where = f"; wrote {out / 'registration'}"
    state = "registered" if registration.converged else "registered (did not converge)"
    print(f"{path}: {why}: a raw scan, {state}: {registration.message}{where}", file=sys.stderr)
    return registration.vertices


def _read_parameters(path: Path, body: Any) -> tuple[Any, Any, Any]:
    """β (S,), θ (J, 3) and the translation (3,) of a parse.json or a
    registration.json (or the folder `sizer register` wrote it to), checked."""
    import numpy as np

    from sizer.apps.resize import check_betas

    if path.is_dir():
        path = path / "registration.json"
    try:
        values = json.loads(path.read_text())
        betas, pose = values["betas"], np.asarray(values["pose"], dtype=np.float64)
        trans = np.asarray(values["trans"], dtype=np.float64)
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as error:
        raise ValueError(f"{path}: not a parse.json or registration.json ({error})") from None
    joints = len(body.joint_names)
    if pose.shape != (joints, 3) or trans.shape != (3,):
        raise ValueError(
            f"{path}: expected pose ({joints}, 3) and trans (3,), "
            f"got {pose.shape} and {trans.shape}"
        )
    if not (np.all(np.isfinite(pose)) and np.all(np.abs(trans) < 1e3)):
        raise ValueError(f"{path}: non-finite pose or a translation past 1 km")
    try:
        return check_betas(betas, body), pose, trans
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None


def _body_parameters(args: argparse.Namespace, body: Any) -> tuple[Any, Any, Any]:
    """β, θ and the translation from --betas or --params (a parse.json);
    θ and the translation from --params only."""
    from sizer.apps.resize import check_betas

    if args.params is not None:
        return _read_parameters(args.params, body)
    return check_betas(args.betas or [0.0], body), None, None


def _classes(args: argparse.Namespace) -> list[str]:
    from sizer.models.pretrained import pretrained_classes

    if args.classes:
        return list(args.classes)
    raise ValueError(
        "say which garments the mesh wears with --classes (one upper, one lower); "
        f"shipped parsers: {[c for c in pretrained_classes('parser') if c != 'body']}"
    )


def _parse(args: argparse.Namespace) -> int:
    from sizer import io
    from sizer.apps import parse_mesh
    from sizer.body import default_body

    body = default_body()
    classes = _classes(args)
    parsed = parse_mesh(_registered_mesh(args.mesh, body, args.out), classes, body)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, mesh in parsed.meshes().items():
        io.save_mesh(args.out / f"{name}.obj", mesh)
    values = {
        "betas": parsed.betas.tolist(),
        "pose": parsed.pose.tolist(),
        "trans": parsed.trans.tolist(),
    }
    (args.out / "parse.json").write_text(json.dumps(values, indent=1))
    print(
        f"wrote body.obj, smooth_body.obj, {', '.join(f'{c}.obj' for c in classes)} and "
        f"parse.json (betas, pose, trans) to {args.out}"
    )
    return 0


def _resize(args: argparse.Namespace) -> int:
    from sizer import io
    from sizer.apps import resize_garment
    from sizer.body import default_body
    from sizer.garments import template

    body = default_body()
    betas, pose, trans = _body_parameters(args, body)
    tpl = template(args.garment_class, body)
    garment = io.load_mesh(args.garment).vertices
    resized = resize_garment(
        garment, args.garment_class, args.size_in, args.to, betas, pose, body, trans=trans
    )
    args.out.mkdir(parents=True, exist_ok=True)
    for size, vertices in resized.items():
        io.save_mesh(args.out / f"{args.garment_class}-{size}.obj", vertices, tpl.faces)
    print(f"wrote {', '.join(f'{args.garment_class}-{s}.obj' for s in resized)} to {args.out}")
    return 0


def _resize_mesh(args: argparse.Namespace) -> int:
    from sizer import io
    from sizer.apps import resize_mesh
    from sizer.body import default_body
    from sizer.garments import template

    body = default_body()
    classes = _classes(args)
    registration = _registered_mesh(args.mesh, body, args.out)
    result = resize_mesh(registration, classes, args.to, args.size_in, body)
    args.out.mkdir(parents=True, exist_ok=True)
    parsed_meshes = result.parsed.meshes()
    io.save_mesh(args.out / "body.obj", parsed_meshes["body"])
    written = ["body.obj"]
    for name, sizes in result.garments.items():
        io.save_mesh(args.out / f"{name}.obj", parsed_meshes[name])
        written.append(f"{name}.obj")
        for size, vertices in sizes.items():
            io.save_mesh(args.out / f"{name}-{size}.obj", vertices, template(name, body).faces)
            written.append(f"{name}-{size}.obj")
    print(f"wrote {', '.join(written)} to {args.out}")
    return 0


def _recommend(args: argparse.Namespace) -> int:
    from sizer.apps import Session, parse_mesh, recommend
    from sizer.body import default_body

    if args.mesh is not None and args.bare == bool(args.wearing):
        raise ValueError(
            "recommend --mesh: say whether the scan is bare (--bare: every class sized on "
            "the person's own surface) or which garments it wears (--wearing CLASS...)"
        )
    if args.mesh is None and (args.bare or args.wearing):
        raise ValueError("recommend: --bare and --wearing go with --mesh")
    if args.mesh is not None and args.bare:
        return _recommend_bare(args)
    if args.garment_class is None:
        raise ValueError("recommend: give --class (every class at once: --mesh SCAN --bare)")
    body = default_body()
    session = Session(body)
    garment = under = None
    if args.mesh is not None:
        worn = [args.garment_class, *(c for c in args.wearing if c != args.garment_class)]
        parsed = parse_mesh(_registered_mesh(args.mesh, body), worn, session=session)
        betas, pose, trans = parsed.betas, parsed.pose, parsed.trans
        garment, under = parsed.garments[args.garment_class], parsed.body
    else:
        betas, pose, trans = _body_parameters(args, body)
    result = recommend(
        args.garment_class,
        betas,
        pose,
        garment,
        args.size_in,
        args.fit,
        trans=trans,
        session=session,
        under=under,
    )
    print(f"{args.garment_class}: {result.size}")
    for reason in result.reasons:
        print(f"  {reason}")
    if args.out is not None:
        from sizer.apps.fitmap import save_fit_maps
        from sizer.garments import template

        posed = session.posed_body(betas, pose, trans)
        surface = posed.vertices if under is None else under
        faces = body.faces.numpy()
        written = save_fit_maps(
            args.out, result, template(args.garment_class, body), surface, faces
        )
        print(f"wrote {', '.join(path.name for path in written)} to {args.out}")
    return 0


def _recommend_bare(args: argparse.Namespace) -> int:
    from sizer import io
    from sizer.apps import Session, advice_table, recommend_all, save_advice
    from sizer.body import default_body
    from sizer.registration import register

    body = default_body()
    session = Session(body)
    mesh = io.load_mesh(args.mesh)
    faces = mesh.faces if len(mesh.faces) else None
    registration = register(mesh.vertices, faces, body, progress=True, bare=True)
    classes = None if args.garment_class is None else [args.garment_class]
    advice = recommend_all(registration, classes, args.fit, session=session)
    print(f"{args.mesh}: registered bare: {registration.message}", file=sys.stderr)
    print(advice_table(advice))
    if args.out is not None:
        written = save_advice(args.out, advice, session)
        print(f"wrote recommendation.json and {len(written) - 1} fit maps to {args.out}")
    return 0


def _body_model(args: argparse.Namespace) -> Any:
    from sizer import body

    return body.load(args.body)


def _register_scan(args: argparse.Namespace, body: Any) -> tuple[Any, Any, Any]:
    """(the registration, the scan's vertices, its faces or None)."""
    from sizer.apps.register import load_scan_file
    from sizer.registration import register

    vertices, faces = load_scan_file(args.scan)
    registration = register(
        vertices, faces, body, units=args.units, up=args.up, progress=True, bare=args.bare
    )
    return registration, vertices, faces


def _register(args: argparse.Namespace) -> int:
    from sizer.apps.register import write_registration

    body = _body_model(args)
    registration, vertices, faces = _register_scan(args, body)
    written = write_registration(args.out, registration, vertices, faces, body)
    if not registration.converged:
        print(f"sizer register: warning: did not converge: {registration.message}", file=sys.stderr)
    print(
        f"registered {args.scan} ({registration.units}, up {registration.up}) in "
        f"{registration.seconds['total']:.0f} s: {registration.message}; wrote "
        f"{', '.join(written)} to {args.out}"
    )
    return 0


def _measure(args: argparse.Namespace) -> int:
    import torch

    from sizer.body import measure

    body = _body_model(args)
    converged, message = True, ""
    if args.scan.is_dir() or args.scan.suffix == ".json":
        # A registration made before: its body, without fitting again.
        betas, pose, trans = _read_parameters(args.scan, body)
        with torch.no_grad():
            posed = body(
                betas=torch.as_tensor(betas, dtype=body.template.dtype)[None],
                pose=torch.as_tensor(pose, dtype=body.template.dtype)[None],
                trans=torch.as_tensor(trans, dtype=body.template.dtype)[None],
            )
        body_vertices, joints = posed.vertices[0].numpy(), posed.joints[0].numpy()
    else:
        registration, _, _ = _register_scan(args, body)
        body_vertices, joints = registration.body_vertices, registration.joints
        converged, message = registration.converged, registration.message
    measured = measure(
        body_vertices,
        body.faces.numpy(),
        joints,
        body.joint_names,
        body.region_labels.numpy(),
    ).as_dict()
    if args.json:
        print(json.dumps(measured))
    else:
        for name, value in measured.items():
            print(f"{name.removesuffix('_cm').replace('_', ' '):>15}: {value:6.1f} cm")
    if not converged:
        print(f"sizer measure: warning: did not converge: {message}", file=sys.stderr)
    return 0


def _scan_options(parser: argparse.ArgumentParser) -> None:
    from sizer.frames import AXES, UNITS

    parser.add_argument(
        "--units",
        choices=("auto", *UNITS),
        default="auto",
        help="the scan's units (default: auto, from its height; in: inches)",
    )
    parser.add_argument(
        "--up",
        choices=("auto", *AXES),
        default="auto",
        help="the scan's up axis, e.g. --up -z (default: auto, from its floor or shape)",
    )
    parser.add_argument(
        "--bare",
        action="store_true",
        help="the scan shows bare skin (underwear, swimwear): fit the body to all of it "
        "(default: it may be clothing, and the body stays inside it)",
    )
    parser.add_argument(
        "--body", default="default", help="body model: default or an SMPL .pkl/.npz file"
    )


def _demo(args: argparse.Namespace) -> int:
    from sizer.apps.demo import DEMO_OUTFIT, run_demo

    outfit = args.garments if args.garments is not None else DEMO_OUTFIT
    result = run_demo(args.out, seed=args.seed, outfit=outfit)
    print(result.summary, end="")
    print(f"\nwrote {result.out / 'summary.md'}, {result.out / 'viewer.html'} and renders")
    return 0


def _size(parser: argparse.ArgumentParser, *flags: str, **options: Any) -> None:
    # Checked by the apps (one clear line naming the sizes), not by choices.
    options["help"] = f"{options['help']}; one of {' '.join(SIZES)}"
    parser.add_argument(*flags, metavar="SIZE", **options)


def _size_options(parser: argparse.ArgumentParser) -> None:
    _size(parser, "--from", dest="size_in", default="M", help="size worn (default M)")
    _size(parser, "--to", nargs="+", required=True, help="sizes to predict")


def add_commands(commands: Any) -> None:
    """Register the application commands on `commands` (a subparsers action)."""
    parse = commands.add_parser(
        "parse",
        help="split a clothed mesh into garment layers and the body under them",
        description="Parse MESH (an .obj/.ply registered to the body model: same vertex "
        "count and order; any other mesh or point cloud is taken as a raw scan and registered "
        "first, like `sizer register`, into OUT/registration) with the shipped pose/shape "
        "regressors and ParserNets; write the body under the clothing, the smooth body, each "
        "garment (OBJ) and parse.json (betas, pose, trans) to OUT.",
    )
    parse.add_argument("mesh", type=Path, help="clothed mesh: a registration or a raw scan")
    parse.add_argument("-o", "--out", type=Path, required=True, help="output directory")
    parse.add_argument(
        "--classes", nargs="+", metavar="CLASS", help="the garments worn (one upper, one lower)"
    )
    parse.set_defaults(run=_parse)

    resize = commands.add_parser(
        "resize",
        help="a garment on a body in other sizes (SizerNet)",
        description="Resize GARMENT (an .obj registered to the class's template, e.g. from "
        "`sizer parse`) worn in size --from on the body --betas (or --params parse.json) to "
        "each size of --to; write OUT/<class>-<size>.obj.",
    )
    resize.add_argument("garment", type=Path, help="garment mesh on the class's template")
    resize.add_argument("--class", dest="garment_class", required=True, help="garment class")
    _size_options(resize)
    _body_options(resize)
    resize.add_argument("-o", "--out", type=Path, required=True, help="output directory")
    resize.set_defaults(run=_resize)

    tandem = commands.add_parser(
        "resize-mesh",
        help="parse a clothed mesh, then resize every garment in it (paper Fig. 7)",
        description="Parse MESH like `sizer parse`, then resize each garment (worn in --from) "
        "to each size of --to on the parsed body; write the body, the parsed garments and "
        "OUT/<class>-<size>.obj.",
    )
    tandem.add_argument("mesh", type=Path, help="clothed mesh: a registration or a raw scan")
    tandem.add_argument("--classes", nargs="+", metavar="CLASS", help="the garments worn")
    _size_options(tandem)
    tandem.add_argument("-o", "--out", type=Path, required=True, help="output directory")
    tandem.set_defaults(run=_resize_mesh)

    advise = commands.add_parser(
        "recommend",
        help="recommend a garment size for a body from predicted fit",
        description="Predict the garment in every size on the body (--betas, --params, or "
        "--mesh) with SizerNet and recommend the size whose mean gap to the body is nearest "
        "the wanted fit's, ruling out sizes that cut into the body or cling; print the fit "
        "measures behind it (ease at the chest, waist and hip, the tight regions) and the "
        "size the class's size chart gives the body. A scan (--mesh) is either bare "
        "(--bare: registered as skin, every class or --class sized on the person's own "
        "surface, a table) or clothed (--wearing CLASS...: parsed, the garment of --class "
        "resized).",
    )
    advise.add_argument(
        "--class",
        dest="garment_class",
        help="garment class (with --mesh SCAN --bare: default every class, as a table)",
    )
    advise.add_argument(
        "--mesh", type=Path, help="a mesh of the person, registration or raw scan (registered)"
    )
    worn = advise.add_mutually_exclusive_group()
    worn.add_argument(
        "--bare",
        action="store_true",
        help="with --mesh: the scan shows the person in underwear or swimwear; every garment "
        "is sized on their own surface",
    )
    worn.add_argument(
        "--wearing",
        nargs="+",
        default=[],
        metavar="CLASS",
        help="with --mesh: the garments the scan wears (parsed; --class among them)",
    )
    _size(
        advise, "--from", dest="size_in", default="M", help="size of the garment worn (default M)"
    )
    advise.add_argument(
        "--fit", choices=("slim", "regular", "loose"), default="regular", help="wanted fit"
    )
    _body_options(advise)
    advise.add_argument(
        "-o",
        "--out",
        type=Path,
        help="also write each size's fit map (fit-CLASS-SIZE.png: the gap to the body) here; "
        "with --bare every class's, and recommendation.json",
    )
    advise.set_defaults(run=_recommend)

    scan_help = "a raw scan: a mesh or point cloud (.obj/.ply) in m, cm, mm or in, any up axis"
    register = commands.add_parser(
        "register",
        help="register a raw scan to the body model (SMPL+D)",
        description="Fit the body model's pose and shape to SCAN (a body-scanner or "
        "photogrammetry mesh, or a point cloud with no faces; units, up axis, facing, floor "
        "and debris are found), then per-vertex offsets onto it; write OUT/registration.obj "
        "(the body's topology, body frame: metres, Z up, facing -Y), body.obj (the smooth "
        "body), registration.json (betas, pose, trans, scan_to_body, units and up used, "
        "residuals in mm, unexplained share, seconds) and registration.png.",
    )
    register.add_argument("scan", type=Path, help=scan_help)
    register.add_argument("-o", "--out", type=Path, required=True, help="output directory")
    _scan_options(register)
    register.set_defaults(run=_register)

    measure = commands.add_parser(
        "measure",
        help="body measurements (cm) of a scan or registration",
        description="Register SCAN and print the tape-measure body measurements of the "
        "body under it, in cm: height, chest, underbust, waist, hip, thigh, knee, calf, "
        "upper arm, wrist, neck, shoulder width, arm length, inseam. SCAN may also be a "
        "registration made before (the folder `sizer register` or `sizer parse` wrote, "
        "its registration.json, or a parse.json): measured without fitting again.",
    )
    measure.add_argument("scan", type=Path, help=f"{scan_help}; or a registration folder or .json")
    measure.add_argument("--json", action="store_true", help="print one JSON object")
    _scan_options(measure)
    measure.set_defaults(run=_measure)

    demo = commands.add_parser(
        "demo",
        help="the main job: dress, parse, resize, render (a few minutes)",
        description="Drape a new subject in a t-shirt and pants in every size (needs the sim "
        "extra), parse the size-M mesh, resize its garments to every size and recommend "
        "sizes with the shipped networks; write OBJs, PNG renders, heat maps, viewer.html "
        "and summary.md (errors against the draped sizes) to OUT.",
    )
    demo.add_argument("--out", type=Path, default=Path("demo_output"), help="output directory")
    demo.add_argument("--seed", type=integer(0), default=7, help="the subject's shape seed")
    demo.add_argument(
        "--garments",
        nargs=2,
        metavar="CLASS",
        help="an upper and a lower class (default: the demo's outfit, t-shirt and pants)",
    )
    demo.set_defaults(run=_demo)


def _body_options(parser: argparse.ArgumentParser) -> None:
    source = parser.add_mutually_exclusive_group()
    source.add_argument(
        "--betas",
        nargs="+",
        type=finite_float,
        metavar="B",
        help="shape coefficients (default: mean)",
    )
    source.add_argument(
        "--params", type=Path, help="parse.json from `sizer parse` (betas, pose, trans)"
    )
