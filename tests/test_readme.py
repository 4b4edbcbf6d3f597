"""The README's promises: the new-loss example works as printed, in under 20 lines."""

import math
import re
import sys
from pathlib import Path

import pandas as pd
import pytest

from asymq.config import compose
from asymq.rundir import population
from asymq.train import train
from conftest import SHORT, summary

README = (Path(__file__).parents[1] / "README.md").read_text()


@pytest.mark.slow  # trains a run
def test_readme_new_loss_example_trains(tmp_path, monkeypatch):
    section = README.split("## Adding an asymmetric loss")[1].split("\n## ")[0]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    yaml = re.search(r"```yaml\n(.*?)```", section, re.S).group(1)
    assert len(code.strip().splitlines()) + len(yaml.strip().splitlines()) < 20
    module = tmp_path / "my_losses.py"
    module.write_text("import torch\nfrom torch import Tensor\nfrom asymq.losses import CriticLoss\n\n" + code)
    conf = tmp_path / "conf" / "loss"
    conf.mkdir(parents=True)
    (conf / "expectile.yaml").write_text(yaml.replace("asymq.losses.Expectile", "my_losses.Expectile"))
    monkeypatch.syspath_prepend(str(tmp_path))
    cfg = compose([f"hydra.searchpath=[file://{tmp_path / 'conf'}]", "loss=expectile", "loss.tau=0.8", *SHORT])
    [final] = train(population([cfg], [tmp_path / "run"]))
    assert final is not None and summary(tmp_path / "run")["status"] == "finished"
    df = pd.read_csv(tmp_path / "run" / "train.csv")
    assert math.isclose(df.w_max.iloc[-1] / df.w_min.iloc[-1], 0.8 / 0.2, rel_tol=1e-5)
    assert "my_losses" in sys.modules
