"""A reader written from spec/container.md alone (h5py + numpy): it walks the BBIO blocks reading only
the chunks on the search path and must agree with the C++ reader (`metacell stab`) and a linear scan."""
import json
import os
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from support import Checks, make_container, metacell, tempdir  # noqa: E402


class SpecReader:
    """Spec §5.3, verbatim: blocks are read as whole chunks, on demand."""

    def __init__(self, path, field):
        self.file = h5py.File(path, "r")
        group = self.file["MetaCell/Fields/" + field]
        self.nodes = group["BBIONodes"]
        self.entries = group["BBIOEntries"]
        self.B = int(group.attrs["NodesPerBlock"][0])
        self.E = int(group.attrs["EntriesPerBlock"][0])
        self.range = group["Range"][...]
        self.blocks_read = 0

    def _node_block(self, b, cache):
        if ("n", b) not in cache:
            cache[("n", b)] = self.nodes[b * self.B:(b + 1) * self.B]
            self.blocks_read += 1
        return cache[("n", b)]

    def _entry(self, j, cache):
        b = j // self.E
        if ("e", b) not in cache:
            cache[("e", b)] = self.entries[b * self.E:(b + 1) * self.E]
            self.blocks_read += 1
        return cache[("e", b)][j - b * self.E]

    def stab(self, q):
        cache, hits, node = {}, [], 0
        while node != -1:
            n = self._node_block(node // self.B, cache)[node % self.B]
            split = n["Split"]
            for j in range(int(n["EntryCount"])):
                e = self._entry(int(n["EntryOffset"]) + j, cache)
                if q < split:
                    if e["Lo"] > q:
                        break
                    hits.append(int(e["LoMetaCell"]))
                elif q > split:
                    if e["Hi"] < q:
                        break
                    hits.append(int(e["HiMetaCell"]))
                else:
                    hits.append(int(e["LoMetaCell"]))
            if q == split:
                break
            node = int(n["Left"]) if q < split else int(n["Right"])
        return sorted(hits)


def main():
    c = Checks()
    with tempdir() as tmp:
        path = make_container(tmp, "synthetic:24", size=300)
        for field in ("Radius", "Wave"):
            reader = SpecReader(path, field)
            lo, hi = reader.range[:, 0].min(), reader.range[:, 1].max()
            values = list(np.linspace(lo - 0.1, hi + 0.1, 41)) + list(reader.range[:7].ravel())
            cpp = json.loads(metacell("stab", path, "--field", field, *[f"--value={v!r}" for v in values]).stdout)
            for v, answer in zip(values, cpp):
                scan = [i for i, (a, b) in enumerate(reader.range) if a <= v <= b]
                before = reader.blocks_read
                mine = reader.stab(v)
                c.check(mine == scan, f"{field} {v}: spec reader {mine[:5]}... != linear scan {scan[:5]}...")
                c.check(mine == answer["metacells"], f"{field} {v}: spec reader disagrees with C++ reader")
                c.check(reader.blocks_read - before == answer["bbio_blocks_read"],
                        f"{field} {v}: blocks read {reader.blocks_read - before} != C++ {answer['bbio_blocks_read']}")
            c.check(len(reader.range) > 100, "enough meta-cells for a multi-block tree")
    c.finish()


if __name__ == "__main__":
    main()
