"""Monte-Carlo and grid sweeps over the plant's tolerances (``maglevctl sweep``).

    --vary KEY=SPEC --spec.parse--> Vary --spec.draw(seed, i)--> Sample (params, overrides)
      --executors.{serial,processes,dask}--> worker.Worker.run --sample.run_sample--> row
      --store.ParquetOut--> FILE.parquet;  rows --stats--> summary, sensitivity

The program is compiled once per worker (worker.py); the one place where the sampled plant
meets the nominal stage is sample.run_sample (until --plant lands, issue 10, the overrides
change the nominal stage too). docs/sweep.md describes the command.
"""

from maglevctl.sweep.driver import Outcome, Sweep, run
from maglevctl.sweep.keys import SpecError
from maglevctl.sweep.sample import RunOptions, run_sample
from maglevctl.sweep.worker import Job, SweepError

__all__ = ["Job", "Outcome", "RunOptions", "SpecError", "Sweep", "SweepError", "run", "run_sample"]
