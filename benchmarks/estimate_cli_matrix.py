"""The 5 MW results through the command line, for each choice of identification record.

Runs the issue's commands as a user would (`towerwind identify DATA --out tower.json`
with identify's defaults, then `towerwind estimate DATA --turbine nrel-5mw --model
tower.json --json`, default method `fused`, calibration made on the model's own
identification record) for every pair of shared NREL 5 MW records, and prints the
metrics against RtVAvgxh / RtAeroFxh (t >= 60 s, 1 mm noise on TTDspFA).

    .venv/bin/python benchmarks/estimate_cli_matrix.py      # about 30 s
"""

from __future__ import annotations

import json
import sys
import tempfile
import warnings
from pathlib import Path

from typer.testing import CliRunner

from towerwind.cli import app

sys.path.insert(0, str(Path(__file__).resolve().parent))
from estimate_openfast import DATA

RECORDS = ("NREL5MW_U14_PRBS_s1403", "NREL5MW_U14_TIB_s1401", "NREL5MW_U14_TIB_s1402",
           "NREL5MW_U11_TIB_s1101")
KEYS = (("wind_rmse_mps", "{:.3f}"), ("wind_bias_mps", "{:+.3f}"),
        ("wind_correlation", "{:.3f}"), ("wind_lag_s", "{:+.3f}"),
        ("coherence_mid", "{:.3f}"), ("thrust_mean_abs_error_percent", "{:.1f}"))


def main() -> None:
    warnings.simplefilter("ignore")
    runner = CliRunner()
    print("| identified on | test record | " + " | ".join(k for k, _ in KEYS) + " |")
    print("|---|---|" + "---|" * len(KEYS))
    with tempfile.TemporaryDirectory() as tmp:
        for ident in RECORDS:
            model = Path(tmp) / f"{ident}.json"
            r = runner.invoke(app, ["identify", str(DATA / ident / f"{ident}.outb"),
                                    "--out", str(model)])
            if r.exit_code != 0:
                print(f"identify {ident} failed: {r.output}")
                continue
            for test in RECORDS:
                if test == ident:
                    continue
                r = runner.invoke(app, ["estimate", str(DATA / test / f"{test}.outb"),
                                        "--turbine", "nrel-5mw", "--model", str(model),
                                        "--out", str(Path(tmp) / "est.nc"), "--json"])
                if r.exit_code != 0:
                    print(f"estimate {test} failed: {r.output}")
                    continue
                m = json.loads(r.output[r.output.index("{"):])["methods"]["fused"]
                cells = [fmt.format(m[k]) for k, fmt in KEYS]
                print(f"| {ident} | {test} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
