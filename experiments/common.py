"""What every experiment script shares: its command line and how it saves a figure."""

import argparse
import json


def main_for(doc, name, run, argv=None):
    """``python -m experiments.NAME [--quick] [--out DIR]``: call ``run(out, quick)``, print its numbers."""
    parser = argparse.ArgumentParser(description=doc.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="CI size (see the module docstring)")
    parser.add_argument("--out", default=f"experiments/out/{name}")
    args = parser.parse_args(argv)
    print(json.dumps(run(args.out, args.quick), indent=2, default=float))


def save_figure(fig, path):
    """Lay out, write as a 120 dpi PNG and close."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
