"""Reports of a run that know nothing of the plant: operability measures and figure helpers.

``ruledsl.report.operability`` computes the operator input dose and lever reversals per input
channel (the paper's section 7); ``ruledsl.report.figures`` holds plotting helpers shared by the
plants' figure code (it imports matplotlib only when a figure is drawn).  Plant-specific KPIs and
figures live with the plant (``PlantSpec.kpis`` / ``PlantSpec.figures``).
"""

from __future__ import annotations

from .operability import DEAD_BAND, flat_operability, input_dose, operability, reversals

__all__ = ["DEAD_BAND", "flat_operability", "input_dose", "operability", "reversals"]
