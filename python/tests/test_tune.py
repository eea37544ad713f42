"""ortholab.tune() with constraints, an uncertainty block, draws and jobs
(docs/tune.md): the same files as the CLI's, whatever the jobs."""
import json
import os

import ortholab

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__))))
EXP = os.path.join(ROOT, "experiments", "spring_1dof_impedance.json")


def test_constraints_draws_and_jobs(tmp_path):
    spec = json.load(open(EXP))
    spec["duration"] = 1.0
    spec["model"] = os.path.join(ROOT, "mjcf", "spring_1dof.xml")
    spec["uncertainty"] = {"seed": 2, "draws": 3, "parameters": {
        "controller.md": {"relative": [-0.2, 0.2]}}}
    exp = tmp_path / "exp.json"
    exp.write_text(json.dumps(spec))
    outs = []
    for jobs in (1, 2):
        t = ortholab.tune(str(exp), {"controller.kd": (200, 2000)}, "ah",
                          algorithm="cobyla", max_evals=3, draws=2,
                          constraints=["max(ah) <= 1000"], jobs=jobs,
                          out=tmp_path / f"j{jobs}")
        assert t.best["draws"] == 2
        c = t.best["constraints"][0]
        assert c["expression"] == "max(ah) <= 1000" and c["met"]
        assert c["margin"] == 1000 - c["value"]
        outs.append((tmp_path / f"j{jobs}" / "best.json").read_text())
    assert outs[0] == outs[1]
