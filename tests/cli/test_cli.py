"""The command-line contract (issue 2, item 8) and bad input (exit code 2, nothing written)."""

import json

import pytest

from polyopt.cli import build_parser, main


def test_every_subcommand_has_help(capsys):
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name in sub.choices:
        with pytest.raises(SystemExit) as e:
            main([name, "--help"])
        assert e.value.code == 0
        assert "usage" in capsys.readouterr().out


def test_constants_json(capsys):
    assert main(["constants", "--preset", "physical", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    for k in ("mu", "L1", "L2", "L3", "eta", "omega_inplane", "omega_outofplane",
              "time_unit_s", "length_unit_km"):
        assert k in doc
    assert doc["L2"] == pytest.approx(1.1556821631, abs=1e-9)  # NOTES.md


def test_run_json_contract(tmp_path, capsys):
    rc = main(["run", "scenario1", "--set", "horizon=1.0", "--json", "--results", str(tmp_path)])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "ok" and doc["reason"] == "completed" and doc["steps"] == 10
    for k in ("final_error", "e_rms_paper", "e_rms", "ee_paper", "ee_paper_hours", "ee_l2",
              "delta_v_mps"):
        assert k in doc["metrics"]
    assert "wall_s" in doc and doc["run_dir"]
    run_dir = tmp_path / doc["run_dir"].split("/")[-1]
    for f in ("config.json", "metrics.json", "arrays.npz", "provenance.json", "infos.json"):
        assert (run_dir / f).exists()
    prov = json.loads((run_dir / "provenance.json").read_text())
    assert "commit" in prov["git"] and "numpy" in prov["versions"]


@pytest.mark.parametrize("argv, needle", [
    (["run", "scenario1", "--set", "bogus=1"], "bogus"),
    (["run", "scenario1", "--set", "delta_bar=-0.1"], "delta_bar"),
    (["run", "scenario1", "--set", "u_max=0"], "u_max"),
    (["run", "scenario1", "--set", "u_max=-1"], "u_max"),
    (["run", "scenario4", "--set", "initial_state.state=[1.0, 2.0, 3.0]"], "initial_state.state"),
    (["run", "scenario1", "--controller", "pid"], "controller"),
    (["run", "scenario1", "--set", "preset=moon"], "preset"),
    (["constants", "--preset", "moon"], "preset"),
])
def test_bad_input_exits_2_with_one_line(argv, needle, tmp_path, capsys):
    store = tmp_path / "store"
    rc = main(argv + (["--results", str(store)] if argv[0] == "run" else []))
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and needle in err
    assert not store.exists()
