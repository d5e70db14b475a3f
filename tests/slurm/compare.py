#!/usr/bin/env python3
"""Compares the local engine's outputs (REFERENCE) with the Slurm engine's (OTHER), file by file.

Every file under REFERENCE must exist under OTHER with the same bytes. The one exception is an
HDF5 file whose only difference is an attribute that records wall time (dqn-train's
train_seconds): such a file must match in every dataset and every other attribute. Files only
under OTHER (the Slurm logs, the figures the Slurm jobs also make) are not compared.
  compare.py REFERENCE OTHER
"""
import filecmp
import os
import sys

import h5py
import numpy as np

TIMING_ATTRIBUTES = {"train_seconds"}


def same_h5(a, b):
    """Differences between two HDF5 files, ignoring TIMING_ATTRIBUTES; an empty list if none."""
    out = []
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        def attrs(name, oa, ob):
            ka = set(oa.attrs) - TIMING_ATTRIBUTES
            kb = set(ob.attrs) - TIMING_ATTRIBUTES
            if ka != kb:
                out.append(f"{name}: attributes {sorted(ka ^ kb)} in one file only")
            for k in ka & kb:
                if not np.array_equal(np.asarray(oa.attrs[k]), np.asarray(ob.attrs[k])):
                    out.append(f"{name}: attribute {k} differs")

        def visit(name, oa, ob):
            attrs(name, oa, ob)
            if isinstance(oa, h5py.Dataset):
                if not isinstance(ob, h5py.Dataset) or oa.shape != ob.shape or oa.dtype != ob.dtype:
                    out.append(f"{name}: not the same kind, shape or type")
                elif not np.array_equal(oa[()], ob[()]):
                    out.append(f"{name}: values differ")
                return
            if set(oa) != set(ob):
                out.append(f"{name}: members {sorted(set(oa) ^ set(ob))} in one file only")
            for k in set(oa) & set(ob):
                visit(f"{name.rstrip('/')}/{k}", oa[k], ob[k])

        visit("/", fa, fb)
    return out


def main(ref, other):
    n, bad = 0, []
    for root, _, files in os.walk(ref):
        for f in sorted(files):
            a = os.path.join(root, f)
            rel = os.path.relpath(a, ref)
            b = os.path.join(other, rel)
            n += 1
            if not os.path.exists(b):
                bad.append(f"{rel}: missing")
            elif not filecmp.cmp(a, b, shallow=False):
                diffs = same_h5(a, b) if f.endswith(".h5") else ["bytes differ"]
                bad += [f"{rel}: {d}" for d in diffs]
    for line in bad:
        print(f"compare: {line}", file=sys.stderr)
    print(f"compare: {n} files of {ref} against {other}: {'same' if not bad else f'{len(bad)} differences'}",
          file=sys.stderr)
    return 1 if bad or n == 0 else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1], sys.argv[2]))
