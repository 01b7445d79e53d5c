"""REPORT.md section "The exact optimum beside the greedy planners" (issue 16, part 2), from the
files the exact study wrote (:func:`greedy_perspectives.runs.study_exact.write_exact_study`,
``<out>/exact``): the ratio table of ``study.json``'s summary, the histogram, the worst instance.
A missing or unreadable ``study.json`` makes the section say "not run".
"""

from __future__ import annotations

from pathlib import Path

from .data import NOT_RUN, load_study

__all__ = ["exact_section", "EXACT_FOLDER"]

#: The exact study's folder under the results folder.
EXACT_FOLDER = "exact"


def exact_section(out: Path | None) -> list[str]:
    """The section's lines (``out``: the results folder; None or no study: "not run")."""
    from ..runs.study_exact import table_markdown

    L = ["## The exact optimum beside the greedy planners", ""]
    obj = load_study(out, EXACT_FOLDER, "summary")
    if obj is None:
        return L + [f"Exact study: {NOT_RUN} (`reproduce` without `--no-exact`, or `greedy-perspectives study exact "
                    "--out <this folder>/exact`).", ""]
    n = len(obj.get("instances", ()))
    L += [f"{n} random small instances (seed {obj.get('seed')}: 8 × 8 maps with random obstacles, 1-2 actors, "
          "2 robots, horizons 4-6; `planner: exact` is the joint optimum by dynamic programming). Ratio = the "
          "planner's objective (view reward plus stationary reward) over the optimum of the same problem: "
          "sequential and round robin against the constrained optimum, Seq. w/o (nocol) against the "
          "unconstrained one (the setting of the paper's 1/2 guarantee).", "", table_markdown(obj["summary"])]
    worst = obj.get("worst")
    seq = next((r for r in obj["summary"] if r["planner"] == "sequential"), None)
    if seq is not None:
        L.append(f"The greedy guarantee is 1/2; sequential planning reaches {seq['mean']:.4f} of the optimum on "
                 f"average and {seq['min']:.4f} at worst, and is optimal in {100 * seq['optimal']:.0f}% of the "
                 "instances.")
    L.append("")
    folder = f"{EXACT_FOLDER}/"
    base = Path(out) / EXACT_FOLDER  # type: ignore[arg-type]  # out is not None: obj was loaded from it
    if (base / "histogram.png").is_file():
        L += [f"![exact ratios]({folder}histogram.png)", "", "*Ratio to the optimum per instance.*", ""]
    if worst and (base / "worst.png").is_file():
        L += [f"![worst instance]({folder}worst.png)", "",
              f"*The worst instance for sequential planning ({worst['scenario']}): sequential "
              f"{worst['sequential']:.1f} against the optimum {worst['exact']:.1f} "
              f"(×{worst['sequential'] / worst['exact']:.4f}), both plans "
              "from above.*", ""]
    L.append(f"Cost: {obj.get('seconds', float('nan')):.1f} s for the study (one in-memory oracle per instance).")
    return L + [""]
