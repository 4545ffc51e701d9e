"""Lay out a 100 mm wafer with 10 x 10 mm fields and compare the exposure orders.

Run:  python examples/wafer_grid.py [OUT_DIR]
Writes wafer_grid.csv and wafer_grid.prog into OUT_DIR (default: a new temporary folder,
whose name it prints, so that nothing lands in the checkout). The program exposes each site once the stage is in position (expose=, the default
of `maglevctl grid --format prog`); `maglevctl run OUT_DIR/wafer_grid.prog` runs it.
"""

import sys
import tempfile
from pathlib import Path

from maglevctl.grid import plan_wafer
from maglevctl.grid.formats import to_csv, to_prog
from maglevctl.io import write_text_atomic
from maglevctl.stage import load_stage


def main(out_dir: str | None = None) -> None:
    stage = load_stage()  # the paper's stage: +-60 mm travel, 24.8 mm/s
    layout = plan_wafer(stage, 100e-3, (10e-3, 10e-3), scribe_m=0.1e-3, edge_m=3e-3,
                        order="fastest", compare=True)
    print(f"{layout.count} complete fields (gross-die estimate {layout.dpw_estimate:.1f}), "
          f"offset {layout.offset_m[0] * 1e3:.3f}, {layout.offset_m[1] * 1e3:.3f} mm ({layout.offset_mode})")
    for name, t in layout.move_times_s.items():
        print(f"  {name:10s} {t:8.3f} s")
    layout.require_reachable()  # a 100 mm wafer fits the 120 mm travel
    out = Path(out_dir) if out_dir else Path(tempfile.mkdtemp(prefix="wafer_grid-"))
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "wafer_grid.csv", to_csv(layout))
    write_text_atomic(out / "wafer_grid.prog", to_prog(layout))
    print(f"wrote {out / 'wafer_grid.csv'} and {out / 'wafer_grid.prog'}")


if __name__ == "__main__":
    main(*sys.argv[1:2])
