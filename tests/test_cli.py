import re

from typer.testing import CliRunner

from stewart.cli import app

runner = CliRunner()


def test_model_mathworks_prints_the_plant():
    res = runner.invoke(app, ["model", "mathworks"], env={"COLUMNS": "160"})
    assert res.exit_code == 0, res.output
    out = res.output
    assert out.count("4078.69") == 6  # six equal holding forces
    assert "3.1538" in out and "cond(J) at home" in out and "eig(M)" in out
    total = float(re.search(r"total weight: ([\d.]+) N", out).group(1))
    assert abs(total - (1216.9 + 6 * (92.11 + 51.81)) * 9.81) < 0.01


def test_model_unknown_preset_exits_2_with_suggestion():
    res = runner.invoke(app, ["model", "mathwork"])
    assert res.exit_code == 2
    assert "did you mean 'mathworks'" in res.output


def test_model_save_and_reload(tmp_path):
    path = tmp_path / "plant.toml"
    res = runner.invoke(app, ["model", "liu-6-3", "--save", str(path)])
    assert res.exit_code == 0 and path.exists()
    res2 = runner.invoke(app, ["model", str(path)], env={"COLUMNS": "160"})
    assert res2.exit_code == 0 and "liu-6-3" in res2.output


def test_model_bad_file_exits_2(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "x"\nhome_hieght = 2.0\n')
    res = runner.invoke(app, ["model", str(path)])
    assert res.exit_code == 2
    assert "home_hieght" in res.output and "home_height" in res.output
