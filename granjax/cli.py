"""Command line.

    granjax run SCENE.toml [-o OUT.h5] [--resume | --overwrite] [--no-progress]
    granjax demo [-o OUT.h5] [--resume | --overwrite] [--no-progress]
    granjax ring RING.toml [-o OUT.h5] [--resume | --overwrite] [--no-progress]     (an alias of run)
    granjax export RUN.h5 --format xyz|vtu|lammps-dump -o OUT [--member K] [--frames SPEC]
    granjax plot RUN.h5 [-o OUT.png] [--frame K]

A scene is read and validated before JAX is imported (JAX and jax-md take seconds to load), so
``--help`` and a refused scene answer at once; the run's machinery loads only when it is needed.
An existing output is never replaced unless ``--overwrite`` says so, and a run's output, folder,
free space and checkpoint are checked before anything is written (:mod:`granjax.io.outputs`);
every refusal or fault ends with exit code 2 and one line naming the file, the cause and the fix.
"""

import argparse
import sys
import time

from granjax.dynamics.timestep import EnergyRunaway
from granjax.io.outputs import check_folder, check_paths


def _parser():
    parser = argparse.ArgumentParser(prog="granjax", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True)
    run_parser = commands.add_parser("run", help="run a TOML scene")
    run_parser.add_argument("scene", help="path of the TOML scene")
    run_parser.add_argument("-o", "--output", help="H5MD output file (default: SCENE.h5)")
    demo_parser = commands.add_parser("demo", help="run the embedded homogeneous cooling scene")
    demo_parser.add_argument("-o", "--output", default="demo.h5", help="H5MD output file (default: demo.h5)")
    ring_parser = commands.add_parser("ring", help="run a ring scene (an alias of run)")
    ring_parser.add_argument("scene", help="path of the TOML ring scene")
    ring_parser.add_argument("-o", "--output", help="H5MD output file (default: SCENE.h5)")
    for sub in (run_parser, demo_parser, ring_parser):
        choice = sub.add_mutually_exclusive_group()
        choice.add_argument("--resume", action="store_true", help="continue from OUTPUT.ckpt")
        choice.add_argument("--overwrite", action="store_true", help="replace an existing OUTPUT (and its checkpoint)")
        sub.add_argument("--no-progress", action="store_true", help="no progress bar")
    export_parser = commands.add_parser("export", help="write the snapshots of a run for OVITO, ParaView, ASE, LAMMPS tools")
    export_parser.add_argument("run", help="H5MD file written by granjax")
    export_parser.add_argument("--format", required=True, choices=("xyz", "vtu", "lammps-dump"),
                               help="xyz: extended XYZ (OVITO, ASE); vtu: VTK unstructured grid (ParaView), one file "
                                    "per frame plus a .pvd series; lammps-dump: LAMMPS text dump")
    export_parser.add_argument("-o", "--output", required=True, help="output file")
    export_parser.add_argument("--member", type=int, help="ensemble member K only (default: all, with a member id)")
    export_parser.add_argument("--frames", default=":", help="frames as a Python slice or list: ':' (all, default), "
                                                             "'-1' (last), '0:10:2', '0,5,9'")
    plot_parser = commands.add_parser("plot", help="draw a run's observables and a snapshot to PNG")
    plot_parser.add_argument("run", help="H5MD file written by granjax")
    plot_parser.add_argument("-o", "--output", help="PNG file (default: RUN.png)")
    plot_parser.add_argument("--frame", type=int, default=-1, help="snapshot to draw (default: the last)")
    return parser


def main(argv=None):
    args = _parser().parse_args(argv)
    try:
        if args.command == "export":
            from granjax.io.export import export, parse_frames

            written = export(args.run, args.output, args.format, member=args.member, frames=parse_frames(args.frames))
            print("wrote " + ", ".join(written[:3]) + (f" and {len(written) - 3} more" if len(written) > 3 else ""))
            return 0
        if args.command == "plot":
            from granjax.io.plot import plot_run

            print(f"wrote {plot_run(args.run, args.output, frame=args.frame)}")
            return 0
        if args.command in ("run", "ring"):
            from granjax.scenes.files import load_scene

            scene = load_scene(args.scene)
            output = args.output or args.scene.removesuffix(".toml") + ".h5"
        else:
            from granjax.scenes.files import demo_scene

            scene = demo_scene()
            output = args.output
        check_folder(output)
        check_paths(output, resume=args.resume, overwrite=args.overwrite)
        from granjax.runtime import compilation_cache
        from granjax.runtime.host import configure_cpu

        if "jax" not in sys.modules:  # a command's own process; main() called from Python keeps the caller's set-up
            configure_cpu()  # before the runner's imports: one JAX device per core, freed memory kept
        compilation_cache.enable()
        from granjax.runner import run_scene, summary

        start = time.perf_counter()
        result = run_scene(scene, output, resume=args.resume, progress=not args.no_progress, overwrite=args.overwrite)
    # MemoryLimitError, OutputError and CheckpointError are ValueErrors; an OSError left is a file fault
    except (ValueError, OSError, FloatingPointError, EnergyRunaway) as error:
        print(f"granjax: error: {error}", file=sys.stderr)
        return 2
    print(summary(result.final.scene, result.records, result.snapshots))
    print(f"wall time {time.perf_counter() - start:.1f} s; output {output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
