"""The paper beside the model: every figure Kim & Hu print, next to the one the model computes
from the stage (``maglevctl model``). ``references`` holds the printed and hand-derived figures,
``compare`` builds the side-by-side report and its table, ``plots`` its Bode plots and steps."""
