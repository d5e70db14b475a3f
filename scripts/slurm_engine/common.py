"""What the Slurm engine's modules share: messages, atomic writes, cells and their blocks' files."""
import os
import sys
from dataclasses import dataclass


def die(msg, code=2):
    print(f"slurm-submit: {msg}", file=sys.stderr)
    sys.exit(code)


def say(msg):
    print(f"slurm: {msg}", file=sys.stderr, flush=True)


@dataclass
class Cell:
    recon: str
    field: str
    planner: str
    model: str  # the weights file run-cell passes (every cell records it)
    dep: str  # the model it depends on, "" for planners without one

    @property
    def name(self):
        return f"{self.recon}/{self.field}/{self.planner}"


@dataclass
class Block:
    cell: Cell
    first: int
    last: int


def write(path, text, mode=0o644):
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.chmod(path + ".tmp", mode)
    os.replace(path + ".tmp", path)


def parts_dir(args, cell):
    return os.path.join(args.data, "parts", cell.recon, cell.field, cell.planner)


def episode_file(args, cell, i):
    return os.path.join(parts_dir(args, cell), f"ep-{i:03d}.h5")
