"""The report section ``verification``: Verification summary.
"""

from __future__ import annotations

from imsc_opt.report.document import ReportContext, Section, Table, num, section


@section("verification", "Verification summary")
def verification_section(ctx: ReportContext) -> Section:
    from imsc_opt.verify import STATUS_LABEL, summary_line

    camp = ctx.campaign
    rows = [[ch.name, "-" if ch.status == "n/a" else num(ch.error, 3),
             "-" if ch.status == "n/a" else num(ch.tolerance, 3),
             STATUS_LABEL[ch.status], ch.detail] for ch in camp.checks]
    counts = camp.counts()
    body = [f"Every check of `imsc-opt verify {ctx.case.name}`: a closed form or a model "
            "property against an independent numerical counterpart, with its measured error "
            f"and argued tolerance ({len(rows)} checks).  **{summary_line(counts)}**; "
            f"`n/a` marks a check that does not apply to this case, never counted as a pass.",
            Table(["check", "error", "tolerance", "result", "what was compared"], rows,
                  caption=f"Verification campaign on case {camp.case}.", align="<>><<"),
            f"Campaign fingerprint: `{campaign_fingerprint(camp)}`"]
    return Section("Verification summary", body)


def campaign_fingerprint(camp) -> str:
    """The names and statuses of a campaign's checks, in order, as one line.

    A committed report embeds it so that a test can rerun the campaign and tell whether
    the report is stale (``tests/test_reports_fresh.py``): ``name=status`` joined by ``;``.
    """
    return ";".join(f"{c.name}={c.status}" for c in camp.checks)
