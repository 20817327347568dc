"""Summarise the sessions of tests/mutation/run.sh: per target the mutants made, skipped by the operator
filter, killed and surviving, the score (killed / (killed + survived)), and each survivor's diff.

    python tests/mutation/report.py COSMIC_RAY_BIN OUT TARGET_LINE ...

(run.sh calls it; TARGET_LINE as in targets.txt). Reads each session with `cosmic-ray dump`, whose output is
one JSON array [work item, result] per mutant."""

import json
import subprocess
import sys
from pathlib import Path


def outcomes(cr: Path, session: Path):
    dump = subprocess.run([str(cr / "cosmic-ray"), "dump", str(session)], check=True, capture_output=True, text=True)
    for line in dump.stdout.splitlines():
        item, result = json.loads(line)
        yield item, result


def main(argv):
    cr, out = Path(argv[0]), Path(argv[1])
    total = {"made": 0, "skipped": 0, "unsampled": 0, "killed": 0, "survived": 0, "other": 0}
    survivors = []
    rows = []
    for line in argv[2:]:
        name, module = (part.strip() for part in line.split("|")[:2])
        session = out / name / "session.sqlite"
        if not session.exists():
            rows.append(f"| {name} | `{module}` | not run | | | | | | | |")
            continue
        count = dict.fromkeys(total, 0)
        for item, result in outcomes(cr, session):
            count["made"] += 1
            if result is None:
                count["other"] += 1  # not run (an interrupted session)
            elif result["worker_outcome"] == "skipped" and result.get("output") == "not in the sample":
                count["unsampled"] += 1
            elif result["worker_outcome"] == "skipped":
                count["skipped"] += 1
            elif result["worker_outcome"] == "normal" and result["test_outcome"] == "killed":
                count["killed"] += 1
            elif result["worker_outcome"] == "normal" and result["test_outcome"] == "survived":
                count["survived"] += 1
                m = item["mutations"][0]
                survivors.append((name, m["module_path"], m["start_pos"][0], m["operator_name"],
                                  m.get("definition_name"), result.get("diff") or ""))
            else:
                count["other"] += 1  # incompetent, no test, exception
        for k in total:
            total[k] += count[k]
        tested = count["killed"] + count["survived"]
        score = f"{100 * count['killed'] / tested:.1f} %" if tested else "-"
        if tested and count["unsampled"]:
            p = count["killed"] / tested
            score += f" ± {100 * (p * (1 - p) / tested) ** 0.5:.1f}"  # the binomial standard error of a sample
        timing = (out / name / "time.txt").read_text().strip() if (out / name / "time.txt").exists() else ""
        rows.append(f"| {name} | `{module}` | {count['made']} | {count['skipped']} | {count['unsampled']} | "
                    f"{count['killed']} | {count['survived']} | {count['other']} | {score} | "
                    f"{'; '.join(t.split(': ', 1)[-1] for t in timing.splitlines())} |")
    tested = total["killed"] + total["survived"]
    print("| target | module | mutants | skipped (operators) | not in the sample | killed | survived | other | score "
          "| time |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    score = f"{100 * total['killed'] / tested:.1f} %" if tested else "-"
    print(f"| all | | {total['made']} | {total['skipped']} | {total['unsampled']} | {total['killed']} | "
          f"{total['survived']} | {total['other']} | {score} | |")
    print()
    for name, path, line, op, where, diff in survivors:
        print(f"### {name}: {path}:{line} in {where} ({op})\n")
        print("```diff\n" + diff.strip() + "\n```\n")


if __name__ == "__main__":
    main(sys.argv[1:])
