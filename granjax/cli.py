"""Command line: ``granjax run SCENE.toml [-o OUT.h5] [--resume]``, ``granjax demo [-o OUT.h5]`` and
``granjax ring RING.toml [-o OUT.h5] [--resume]`` (a ring around a central body, thesis ch. 5)."""

import argparse
import sys
import time

from granjax import compilation_cache
from granjax.runner import run, summary
from granjax.scene import demo_scene, load_scene


def main(argv=None):
    parser = argparse.ArgumentParser(prog="granjax", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    run_parser = commands.add_parser("run", help="run a TOML scene")
    run_parser.add_argument("scene", help="path of the TOML scene")
    run_parser.add_argument("-o", "--output", help="H5MD output file (default: SCENE.h5)")
    run_parser.add_argument("--resume", action="store_true", help="continue from OUTPUT.ckpt")
    run_parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    demo_parser = commands.add_parser("demo", help="run the embedded homogeneous cooling scene")
    demo_parser.add_argument("-o", "--output", default="demo.h5", help="H5MD output file (default: demo.h5)")
    demo_parser.add_argument("--resume", action="store_true", help="continue from OUTPUT.ckpt")
    demo_parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    ring_parser = commands.add_parser("ring", help="run a ring scene ([ring] and [run] tables)")
    ring_parser.add_argument("scene", help="path of the TOML ring scene")
    ring_parser.add_argument("-o", "--output", help="H5MD output file (default: SCENE.h5)")
    ring_parser.add_argument("--resume", action="store_true", help="continue from OUTPUT.ckpt")
    ring_parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    compilation_cache.enable()
    if args.command == "ring":
        return _ring(args)

    try:
        if args.command == "run":
            scene = load_scene(args.scene)
            output = args.output or args.scene.removesuffix(".toml") + ".h5"
        else:
            scene = demo_scene()
            output = args.output
        start = time.perf_counter()
        records = run(scene, output, resume=args.resume, progress=not args.no_progress)
    except (ValueError, FileNotFoundError, FloatingPointError) as error:
        print(f"granjax: error: {error}", file=sys.stderr)
        return 2
    print(summary(scene, records))
    print(f"wall time {time.perf_counter() - start:.1f} s; output {output}")
    return 0


def _ring(args):
    from tqdm.auto import tqdm

    from granjax.rings import load_ring, prepare_ring, ring_summary, run_ring
    from granjax.simulation import EnergyRunaway

    output = args.output or args.scene.removesuffix(".toml") + ".h5"
    start = time.perf_counter()
    try:
        scene, settings = load_ring(args.scene)
        duration = settings["orbits"] * scene.kepler_period
        with tqdm(total=round(duration / scene.time_step), unit="step", disable=args.no_progress) as bar:
            records, snapshots, _ = run_ring(prepare_ring(scene), duration, record_every=settings["record_every"],
                                             snapshots=settings["snapshots"], progress=bar, output=output,
                                             resume=args.resume)
    except (ValueError, FileNotFoundError, FloatingPointError, EnergyRunaway) as error:
        print(f"granjax: error: {error}", file=sys.stderr)
        return 2
    print(ring_summary(scene, records, snapshots))
    print(f"wall time {time.perf_counter() - start:.1f} s; output {output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
