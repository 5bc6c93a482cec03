"""Turn pytest-benchmark JSON into markdown tables (the pytest route; run.py writes RESULTS.md).

    python benchmarks/report.py /tmp/bench.json [WORD ...] > tables.md

One table per benchmark group: median, IQR and min (ms), rounds, and the
ratio of the median to OpenCV's median in the same group (the entry whose
`extra_info["peer"]` is "opencv"; blank where a group has none). Above the
tables: the machine, as `benchmarks/conftest.py` recorded it in the JSON.
(`run.py` does not use this: it runs each benchmark file as a script, with
interleaved rounds; this is for a plain `pytest --benchmark-only` run.)
With WORDs, only the groups whose name contains one of them.
"""

import json
import sys

import common


def machine(data) -> list[str]:
    """The machine as `conftest.py` recorded `common.machine()` in the JSON."""
    ours = data["machine_info"].get("jaxtex")
    if ours is None:
        return ["- (no machine record: the JSON was not written by this benchmarks/ folder's conftest.py)"]
    return common.machine_lines(ours, tuple(ours.get("load_average_at_end", ())) or None)


def tables(data, words=()) -> list[str]:
    groups: dict[str, list] = {}
    for b in data["benchmarks"]:
        if not words or any(w in (b["group"] or "") for w in words):
            groups.setdefault(b["group"] or "", []).append(b)
    lines = []
    for group, items in sorted(groups.items(), key=lambda g: (not g[0].startswith("warp"), g[0])):
        items.sort(key=lambda b: b["stats"]["median"])
        opencv = [b["stats"]["median"] for b in items if b["extra_info"].get("peer") == "opencv"]
        header = "| peer | benchmark | median (ms) | IQR (ms) | min (ms) | rounds | × OpenCV |"
        lines += [f"### {group}", "", header, "| --- | --- | ---: | ---: | ---: | ---: | ---: |"]
        for b in items:
            s = b["stats"]
            ratio = f"{s['median'] / opencv[0]:.2f}" if opencv else ""
            times = [f"{s[k] * 1e3:.3f}" for k in ("median", "iqr", "min")]
            cells = [b["extra_info"].get("peer", ""), b["name"], *times]
            lines.append("| " + " | ".join([*cells, str(s["rounds"]), ratio]) + " |")
        lines.append("")
    return lines


def main(path: str, words=()) -> None:
    with open(path) as f:
        data = json.load(f)
    print("\n".join(["**Machine**", "", *machine(data), "", *tables(data, words)]))


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit("usage: python benchmarks/report.py BENCH.json [WORD ...]")
    main(sys.argv[1], sys.argv[2:])
