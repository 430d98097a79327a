"""The benchmark's report, assembled once from its rows: results.md, the time-against-error plots,
and the sections of the README and the docs pages (`bench`, and `bench --tables-from` for an
earlier run's rows). Each table is built once and serves every place it is shown in."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from . import plots, tables
from .report import link


@dataclass
class BenchReport:
    markdown: str                                  # results.md
    figures: list[Path]                            # every picture results.md shows, in order
    sections: dict = field(default_factory=dict)   # marker name -> text, or page -> text (links)


def build(rows: list[dict], meta: dict, out: Path, figures: list) -> BenchReport:
    """The report of these rows (of one run, or several merged), writing the plots into `out`."""
    from .bench import timing_note
    all_rows = rows
    rows = tables.largest_size(all_rows)          # the tables of one frame size; other sizes below
    others = [r for r in all_rows if (r["width"], r["height"]) != (rows[0]["width"], rows[0]["height"])]
    spps = sorted({r["spp"] for r in rows})
    shadow_modes = sorted({r["shadows"] for r in rows})
    written = list(figures)
    for spp in spps:
        for sh in shadow_modes:
            name = "time_vs_error" + ("" if (spp, sh) == (spps[0], shadow_modes[0]) else
                                      f"_spp{spp}_{'shadows' if sh else 'noshadows'}")
            plots.time_vs_error(rows, out / f"{name}.png", spp, sh)
            written.append(out / f"{name}.png")
    command = meta["command"]

    def group(g):
        return list(dict.fromkeys(r["label"] for r in rows if r["group"] == g))
    labels, variant_labels, sweep_labels = group("method"), group("variant"), group("sweep")
    shown = labels + variant_labels + ["sphere"] + group("fixed")
    device = tables.device_line(rows)
    head = [lab for lab in ["sphere"] + labels + variant_labels
            if lab.split(":")[0] in ("sphere", "relaxed", "ipr", "skipping") and
            (":" not in lab or lab.endswith(":cull=true"))]
    head = list(dict.fromkeys(head))

    # every table once
    headline = {spp: tables.headline(rows, spp, head) for spp in spps}
    shipped = {spp: tables.shipped(rows, spp, "skipping") for spp in spps}
    accuracy = tables.accuracy(all_rows) if any(r.get("added_psnr_db") is not None for r in all_rows) else None
    summaries = {(spp, sh): tables.summary(rows, spp, sh, shown) for spp in spps for sh in shadow_modes}
    table1 = tables.table1(rows, ["sphere"] + [lab for lab in labels if lab != "sphere"])
    table2 = tables.table2(rows) if group("ablation") else None
    bounds = tables.bounds_table(rows) if any(r["label"].endswith(":bounds=true") for r in rows) else None
    sweeps = tables.summary(rows, spps[0], shadow_modes[0], sweep_labels + ["sphere"]) if sweep_labels else None
    front = tables.front(all_rows)

    md = [f"# Benchmark\n\n`{command}`\n\n{device} Frame time: {timing_note(meta)}, compile time excluded.\n"]
    for spp in spps:
        md.append(f"## Speed-ups over plain sphere tracing, spp {spp}\n\n{headline[spp]}\n\n"
                  f"## The shipped method against its rivals, spp {spp}\n\n{shipped[spp]}\n")
    if accuracy:
        md.append(f"## Against the converged image ({meta.get('converged', 'see eval/converged.py')})\n\n{accuracy}\n")
    for spp in spps:
        for sh in shadow_modes:
            md.append(f"## spp {spp}, {'shadows' if sh else 'no shadows'}\n\n" + summaries[spp, sh] + "\n")
    md.append("## Table 1 (the paper's shape)\n\n" + table1 + "\n")
    if table2:
        md.append("## Table 2: ablation (the paper's shape)\n\n" + table2 + "\n")
    if bounds:
        md.append("## Bounding volumes\n\n" + bounds + "\n")
    if sweeps:
        md.append(f"## Parameter sweeps (spp {spps[0]}, {'shadows' if shadow_modes[0] else 'no shadows'})\n\n" +
                  sweeps + "\n")
    for w, h in sorted({(r["width"], r["height"]) for r in others}, reverse=True):
        sized = [r for r in others if (r["width"], r["height"]) == (w, h)]
        for spp in sorted({r["spp"] for r in sized}):
            for sh in sorted({r["shadows"] for r in sized}):
                md.append(f"## {w}x{h}, spp {spp}, {'shadows' if sh else 'no shadows'}\n\n" +
                          tables.summary(sized, spp, sh) + "\n")
    md.append("## Figures\n\n" + "\n".join(f"![{Path(p).stem}]({Path(p).name})" for p in written) + "\n")

    made = f"\n\n{device} Made by `{command}`."
    sections: dict = {}
    if front:
        sections["bench-front"] = lambda page: (front + f"\n\n{device} Made by `{command}`; every table: "
                                                f"[{link(out / 'results.md', page)}]({link(out / 'results.md', page)}).")
    if accuracy:
        sections["bench-accuracy"] = accuracy + made
    for spp in spps:
        sections[f"bench-headline-spp{spp}"] = headline[spp] + made
        sections[f"bench-shipped-spp{spp}"] = shipped[spp] + made
        for sh in shadow_modes:
            sections[f"bench-spp{spp}-{'shadows' if sh else 'noshadows'}"] = summaries[spp, sh] + made
    if table2:
        sections["bench-ablation"] = table2 + made
    sections["bench-table1"] = table1 + made
    if sweeps:
        sections["bench-sweeps"] = sweeps + made
    if bounds:
        sections["bench-bounds"] = bounds + made
    sections["bench-figures"] = lambda page: "\n\n".join(
        f"![{Path(p).stem}]({link(out, page)}/{Path(p).name})" for p in written)
    return BenchReport("\n".join(md), written, sections)
