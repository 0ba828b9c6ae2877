"""Published optima of the families' instances (gap and bottleneck sets), beside what this sweep proved."""

from __future__ import annotations

import math

import pandas as pd

from allocbench.analysis.metrics import SUCCESS_RTOL
from allocbench.core.family import get_family
from allocbench.instances.instance_file import Instance


def published_optima(instances: dict[str, Instance], results: pd.DataFrame) -> pd.DataFrame:
    """Each published optimum of a gap or bottleneck instance (its ``reference`` best, on the cost
    scale) against what this sweep proved: equal, below (unattainable), above, or, without a proven
    optimum, where it lies between the certified lower bound and our best known cost."""
    rows = []
    for name, inst in sorted(instances.items()):
        if get_family(inst.problem).paper:
            continue
        for ref in inst.reference:
            cell = results[(results["instance"] == name) & (results["model"] == ref.model)
                           & (results["status"] != "skipped")]
            if ref.best is None or cell.empty:
                continue
            optimum = float(cell["optimum"].iloc[0])
            known, lower = float(cell["best_known"].iloc[0]), float(cell["lower_bound"].iloc[0])
            published = float(ref.best)
            if math.isfinite(optimum):
                tolerance = SUCCESS_RTOL * max(1.0, abs(optimum))
                verdict = ("equals the proven optimum" if abs(published - optimum) <= tolerance else
                           "below the proven optimum: no feasible assignment costs this little"
                           if published < optimum else "above the proven optimum: not optimal")
            elif math.isfinite(lower) and published < lower - SUCCESS_RTOL * max(1.0, abs(lower)):
                verdict = "below the certified lower bound: no feasible assignment costs this little"
            elif math.isfinite(known) and known <= published + SUCCESS_RTOL * max(1.0, abs(published)):
                verdict = "not proven here; our best known cost is no worse"
            else:
                verdict = "not proven here; between the certified lower bound and our best known cost"
            # a maximisation set written as costs offset - p: a relative gap in cost is this many
            # times that gap in profit (cost C against profit n * offset - C)
            offset = inst.generator.get("offset") if inst.generator.get("sense") == "max" else None
            profit = (inst.n_tasks * float(offset) - known) if offset is not None and math.isfinite(known) else math.nan
            rows.append(dict(instance=name, model=ref.model, source=ref.source, published=published,
                             optimum=optimum, best_known=known, lower_bound=lower, verdict=verdict,
                             cost_to_profit=known / profit if profit and math.isfinite(profit) else math.nan))
    return pd.DataFrame(rows, columns=["instance", "model", "source", "published", "optimum", "best_known",
                                       "lower_bound", "verdict", "cost_to_profit"])
