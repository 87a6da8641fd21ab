"""docs/notebooks/tour.ipynb runs from top to bottom (nbclient, the venv's own kernel), every
cell without an error, and is kept in the repository with its outputs stripped."""

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TOUR = ROOT / "docs" / "notebooks" / "tour.ipynb"


def test_the_tour_notebook_is_stripped_and_runs_to_its_end(tmp_path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    raw = json.loads(TOUR.read_text())
    kept = [c for c in raw["cells"] if c["cell_type"] == "code"
            and (c.get("outputs") or c.get("execution_count") is not None)]
    assert not kept, f"{len(kept)} code cells keep outputs: strip them before committing"
    nb = nbformat.read(TOUR, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(TOUR.parent)}})
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    errors = [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    print(f"{len(nb.cells)} cells, {len(images)} pictures; printed:\n{text}")
    assert not errors, errors
    assert len(images) >= 3, "Δ(t), the bed and the phase diagram drawn inline"
    assert "members run: 4" in text
