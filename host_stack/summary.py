"""A run's report (``report.json``) as the lines a person reads at the end of a command.

Holds :func:`report_lines` (frames, increments, gaps, restarts, what was kept out, the first
unreadable lines, the error against a reference) and :func:`error_row` (one row of the
horizontal-error table, :data:`ERROR_HEADER`, from the scorer's figures:
:func:`evaluation.scoring.horizontal_figures`' keys).
"""

from __future__ import annotations

ERROR_HEADER = (f"{'':26s}{'final m':>10s}{'max m':>10s}{'% dist':>10s}{'t>10m s':>10s}{'t>50m s':>10s}"
                f"{'t>100m s':>10s}")


def _cell(v: float | None, spec: str = "10.1f", never: str = "never") -> str:
    return format(v, spec) if v is not None else f"{never:>10s}"


def error_row(label: str, e: dict) -> str:
    """One row of :data:`ERROR_HEADER`: end and maximum error (m), end as % of distance, autonomy."""
    return (f"{label:26s}{e['final_m']:10.2f}{e['max_m']:10.2f}{_cell(e['final_pct'], '10.2f', '-')}"
            f"{_cell(e['autonomy_10m_s'])}{_cell(e['autonomy_50m_s'])}{_cell(e['autonomy_100m_s'])}")


def report_lines(rep: dict, shown_unreadable: int = 5) -> list[str]:
    """The summary of a run's report, line by line."""
    lines = [f"frames seen {rep['frames_seen']}, accepted {rep['frames_accepted']}, "
             f"rejected {rep['frames_rejected_total']} {rep['frames_rejected'] or ''}".rstrip(),
             f"increments {rep['increments']}, gaps {rep['gaps']} (lost {rep['lost_increments']}), "
             f"module restarts {rep['module_restarts']}, navigation records {rep['navigation_records']}"]
    if "kernel_drops" in rep:
        lines.append(f"frames the kernel dropped for the host's socket (receive buffer full): "
                     f"{rep['kernel_drops']}")
    if "coasted" in rep:
        lines.append(f"coasted across {rep['coasted']['gaps']} stretch(es) of unknown motion (a restart, "
                     f"a gap in the samples), {rep['coasted']['seconds']:.2f} s in all")
    if rep.get("increments_dropped"):
        lines.append(f"increments kept out: {rep['increments_dropped']}")
    lines += [f"  {line}" for line in rep["unreadable_lines"][:shown_unreadable]]
    if "errors" in rep:
        lines += ["horizontal error against the reference:", ERROR_HEADER,
                  error_row("host (through CAN)", rep["errors"])]
    return lines
