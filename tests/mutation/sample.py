"""Keep every k-th mutant of a cosmic-ray session and mark the others skipped ("not in the sample"), so that
a large module's score is estimated from a fixed, reproducible sample (docs/testing.md).

    <cosmic-ray's python> tests/mutation/sample.py SESSION K

The mutants still pending after the operator filter are ordered by (line, column, operator, occurrence),
which does not depend on cosmic-ray's random job ids, and the 1st, (K+1)-th, ... are kept. K = 1 keeps all."""

import sys

from cosmic_ray.work_db import use_db
from cosmic_ray.work_item import WorkerOutcome, WorkResult


def main(session, k):
    k = int(k)
    if k <= 1:
        return
    with use_db(session) as db:
        items = sorted(db.pending_work_items,
                       key=lambda w: tuple((tuple(m.start_pos), m.operator_name, m.occurrence) for m in w.mutations))
        for n, item in enumerate(items):
            if n % k:
                db.set_result(item.job_id, WorkResult(output="not in the sample", worker_outcome=WorkerOutcome.SKIPPED))


if __name__ == "__main__":
    main(*sys.argv[1:])
