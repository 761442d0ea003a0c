"""The registration record of an experiment: plain data, naming its code without importing it.

An experiment is registered (:func:`locomotor.experiments.registry.register`) as an
:class:`ExperimentSpec`: its id, one line of description, the files a run may write, and
*entry points*, strings ``"package.module:attribute"`` that say where its config class and
run function are. Everything ``locomotor list`` and ``--overwrite`` need is in the record, so
listing the experiments imports none of them; an entry point is imported only when its
experiment is fetched (:func:`locomotor.experiments.registry.get`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
_ENTRY_POINT = re.compile(rf"{_NAME}(\.{_NAME})*:{_NAME}(\.{_NAME})*")

REPORT_OUTPUTS = ("provenance.json", "report.html")
"""What ``locomotor run ... --report`` adds to any run: where it came from and its page."""

DEFAULT_OUTPUTS = ("config.json", "metrics.json", *REPORT_OUTPUTS)
"""What every run writes: its resolved config and its metrics (and :data:`REPORT_OUTPUTS`
with ``--report``)."""


@dataclass(frozen=True)
class ExperimentSpec:
    """What is registered of an experiment: data only, nothing of it imported.

    Attributes:
        id: Versioned id, e.g. ``hexapod-cpg-v1``; a changed behaviour gets a new version.
        description: One line for ``locomotor list``.
        config: Entry point of its config class, ``"package.module:Class"``; the class
            called without arguments gives the default config (used when no ``--set`` is
            given).
        run: Entry point of its run function, ``"package.module:function"``: see
            :attr:`locomotor.experiments.registry.Experiment.run`.
        evaluate: Entry point of its pure ``evaluate(config, seed)``, which builds,
            simulates and measures in memory and writes nothing; None for an experiment
            without one (a study can vary only an experiment that has one).
        metrics: Entry point of its :class:`~locomotor.metrics.Metrics` class, which
            declares the metric keys before any run; None for an experiment without one.
        outputs: Every file a run may write, as paths relative to its folder
            (``fnmatch`` patterns allowed); ``--overwrite`` removes only these.
        resumes_from: For an experiment that resumes, the log it continues from when run
            again into the same folder (it checks the log is its own): a folder holding
            it is not refused as an earlier run's. None for the others.
    """

    id: str
    description: str
    config: str
    run: str
    evaluate: str | None = None
    metrics: str | None = None
    outputs: tuple[str, ...] = DEFAULT_OUTPUTS
    resumes_from: str | None = None

    def __post_init__(self) -> None:
        # Checked when registered, so that a mistyped entry point fails at once, naming it,
        # and not only when someone first runs the experiment.
        if not isinstance(self.id, str) or not self.id:
            raise ValueError(f"experiment id = {self.id!r}: expected a non-empty string")
        for field_name in ("config", "run", "evaluate", "metrics"):
            value = getattr(self, field_name)
            if value is None and field_name in ("evaluate", "metrics"):
                continue
            if not isinstance(value, str) or not _ENTRY_POINT.fullmatch(value):
                raise ValueError(
                    f"experiment {self.id!r}: {field_name} = {value!r}: expected an entry "
                    "point 'package.module:attribute'"
                )

    @property
    def modules(self) -> frozenset[str]:
        """The modules its entry points name (what fetching the experiment imports)."""
        entries = (self.config, self.run, self.evaluate, self.metrics)
        return frozenset(entry.partition(":")[0] for entry in entries if entry is not None)
