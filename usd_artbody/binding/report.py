"""The binding report: the candidate table after each pass, counts per connection case, every
split and why, the calibration; as text for people and JSON for scripts."""

from __future__ import annotations

import json

import numpy as np

from usd_artbody.binding.bind import BindOptions, BindResult
from usd_artbody.binding.candidate_table import CandidateTable


def report_json(result: BindResult, options: BindOptions) -> dict:
    """The report as a JSON-ready dict."""
    skel = result.skeleton
    return {
        "options": {
            "mode": options.mode,
            "calibration": options.calibration,
            "thickness": options.thickness,
            "minThickness": options.min_thickness,
            "grouping": options.grouping,
            "rigid": options.rigid,
            "exclude": list(options.exclude),
            "include": list(options.include),
            "detect": options.detect,
            "strict": options.strict,
            "smoothMethod": options.smooth_method,
        },
        "fit": result.fit,
        "paths": result.paths,
        "calibration": result.calibration.to_json(),
        "facesets": [
            {
                "name": fs.name,
                "node": fs.node_path,
                "faces": fs.face_count,
                "case": int(result.cases[i]),
            }
            for i, fs in enumerate(result.facesets)
        ],
        "elements": [
            {
                "name": n,
                "id": int(skel.ids[k]),
                "origin": skel.origins[k].tolist(),
                "end": skel.ends[k].tolist(),
            }
            for k, n in enumerate(skel.names)
        ],
        "cases": result.case_counts(),
        "table": result.table.to_json(),
        "grouping": [
            {"faceset": result.facesets[i].name, **d} for i, d in enumerate(result.grouping)
        ],
        "splits": result.splits,
        "pieces": [
            {
                "faceset": result.facesets[p.faceset].name,
                "element": skel.names[p.element],
                "faces": len(p.faces),
                "case": p.case_name,
                "bindFlag": p.bind_flag,
            }
            for p in result.pieces
        ],
        "notes": result.notes,
    }


def report_text(result: BindResult, options: BindOptions) -> str:
    """The report for people."""
    skel = result.skeleton
    cal = result.calibration
    lines = [
        "Skin-skeleton binding report",
        f"  {len(result.facesets)} facesets, "
        f"{sum(f.face_count for f in result.facesets)} faces; {skel.count} skeleton elements",
        f"  split mode: {options.mode}; calibration: {cal.mode}"
        + ("" if cal.mode == "none" else f" (scale {np.round(cal.scale, 6).tolist()}, eq. 3)"),
        "",
    ]
    for p in result.table.history:
        lines.append(CandidateTable.render(p, result.table.elements))
        lines.append("")
    counts = result.case_counts()
    lines.append(
        "Connection test: "
        + ", ".join(f"case {k + 1} {name}: {n}" for k, (name, n) in enumerate(counts.items()))
    )
    for path in result.paths:
        lines.append(f"Path {path['faceset']}: {path['path']} ({path['why']})")
        for bone, why in path.get("nonDeforming", {}).items():
            lines.append(f"  not deforming: {bone}: {why}")
    for s in result.splits:
        made = ", ".join(f"{p['element']} ({p['faces']} faces)" for p in s["pieces"])
        lines.append(f"Split {s['faceset']}: {s['why']} -> {made}")
    for n in result.notes:
        lines.append(f"Note: {n}")
    return "\n".join(lines) + "\n"


def dumps(result: BindResult, options: BindOptions) -> str:
    return json.dumps(report_json(result, options), indent=1) + "\n"
