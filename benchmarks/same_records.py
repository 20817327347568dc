"""Are a campaign's records those of a reference campaign, bit for bit? (the timed campaigns of
docs/performance.md against ``results/paper``; a check, not a timing)

    python benchmarks/same_records.py /tmp/p42/records results/paper/records

Pairs the records of the two folders by file name (a record is named by its member's digest) and compares
each pair with ``compare_records`` of campaign/verify.py (every coordinate and variable but the wall times).
Prints the differing pairs and a count; exits 1 if a record differs or has no reference.
"""
import argparse
import sys
from pathlib import Path

import xarray as xr

from saltation.campaign.verify import compare_records

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("records", type=Path, help="folder of the records to check")
p.add_argument("reference", type=Path, help="folder of the reference records")
a = p.parse_args()
same, bad = 0, 0
for f in sorted(a.records.glob("*.nc")):
    ref = a.reference / f.name
    if not ref.is_file():
        print(f"{f.name}: no reference record")
        bad += 1
        continue
    with xr.open_dataset(f) as new, xr.open_dataset(ref) as old:
        diffs = compare_records(new, old)
    if diffs:
        print(f"{f.name}: differs in " + ", ".join(f"{name} (by {d:.3g})" for name, d in diffs))
        bad += 1
    else:
        same += 1
print(f"{same} of {same + bad} records identical to the reference ({len(list(a.reference.glob('*.nc')))} there)")
sys.exit(1 if bad or not same else 0)
