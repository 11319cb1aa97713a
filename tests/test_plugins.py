"""Methods of one's own: a module outside the repository registers a method, and
``autosearch eval``/``view``/``collect`` run it by ``--plugin`` or by an installed
package's entry point; the run records where its code came from."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from cli import app
from tests.conftest import REPO
from tests.test_cli_worlds import one_line_error
from toolkit import methods
from toolkit.errors import AutosearchError
from toolkit.provenance import file_sha256
from toolkit.worldgen.bank import WorldBank
from toolkit.worldgen.world import World

runner = CliRunner()
EXAMPLE = REPO / "examples" / "lidar_wander.py"

PLUGIN = '''
from toolkit.methods import Method, register
from toolkit.policy import BasePolicy
import numpy as np


class Ahead(BasePolicy):
    def act(self, obs, sim):
        return np.tile([0.3, 0.0], (sim.num_envs, 1))


def build(sim, cfg):
    return Ahead()


METHOD = Method("{name}", "drives straight ahead at 0.3 m/s", f"{{__name__}}:build")
'''


@pytest.fixture()
def registry():
    """Leave the registry as it was: plugins register into the process's registry."""
    saved, origin = dict(methods._REGISTRY), dict(methods._ORIGIN)
    loaded, errors = methods._entry_points_loaded, list(methods._entry_point_errors)
    yield
    methods._REGISTRY.clear()
    methods._REGISTRY.update(saved)
    methods._ORIGIN.clear()
    methods._ORIGIN.update(origin)
    methods._entry_points_loaded, methods._entry_point_errors[:] = loaded, errors


@pytest.fixture()
def bank(tmp_path):
    g = np.ones((24, 30), np.uint8)
    g[1:-1, 1:-1] = 0
    path = tmp_path / "rooms.h5"
    WorldBank([World(g, 0.5, (0.0, 0.0), (2.0, 2.0, 0.0), name="room")]).save(path)
    return path


def test_a_plugin_file_runs_through_eval_and_is_recorded(registry, bank, tmp_path):
    plugin = tmp_path / "elsewhere" / "ahead.py"
    plugin.parent.mkdir()
    plugin.write_text(PLUGIN.format(name="ahead") + "register(METHOD)\n")
    one_line_error(runner.invoke(app, ["eval", "--method", "ahead", "--worlds", str(bank), "--out", str(tmp_path / "x")]),
                   "unknown method 'ahead'")
    out = tmp_path / "runs" / "ahead"  # runs/ does not exist yet
    r = runner.invoke(app, ["eval", "--plugin", str(plugin), "--method", "ahead", "--worlds", str(bank), "--episodes",
                            "2", "--max-steps", "10", "--envs", "2", "--out", str(out), "--threads", "1"])
    assert r.exit_code == 0, r.output
    manifest = json.loads((out / "manifest.json").read_text())
    src = manifest["method_source"]
    assert src["builtin"] is False and src["file"] == str(plugin.resolve()) and src["sha256"] == file_sha256(plugin)
    assert src["loaded_by"] == f"--plugin {plugin}"
    assert manifest["config"]["alpha_range"] is None  # the method takes no alpha
    rows = (out / "episodes.csv").read_text().splitlines()
    # 10 steps of 0.5 s at 0.3 m/s straight ahead: 1.5 m of path in each of the 2 episodes
    assert len(rows) == 3 and all(float(r.split(",")[rows[0].split(",").index("path_m")]) == pytest.approx(1.5)
                                  for r in rows[1:])


def test_the_example_plugin_runs_in_view_and_collect(registry, bank, tmp_path):
    r = runner.invoke(app, ["view", str(bank), "--world", "room", "--plugin", str(EXAMPLE), "--method", "lidar-wander",
                            "--steps", "20", "--out", str(tmp_path / "w.png"), "--threads", "1"])
    assert r.exit_code == 0 and (tmp_path / "w.png").exists(), r.output
    out = tmp_path / "minari" / "mine" / "wander-v0"
    r = runner.invoke(app, ["collect", "--plugin", str(EXAMPLE), "--method", "lidar-wander", "--worlds", str(bank),
                            "--episodes", "2", "--max-steps", "20", "--envs", "2", "--out", str(out), "--threads", "1"])
    assert r.exit_code == 0, r.output
    meta = json.loads((out / "data" / "metadata.json").read_text())
    assert meta["policy"]["source"]["sha256"] == file_sha256(EXAMPLE) and meta["policy"]["alpha_range"] is None
    assert "alpha" not in meta["description"] and meta["total_episodes"] == 2


def test_an_installed_packages_entry_point_is_found_without_plugin(bank, tmp_path):
    site = tmp_path / "site"
    (site / "wanderpkg").mkdir(parents=True)
    (site / "wanderpkg" / "__init__.py").write_text(PLUGIN.format(name="ahead-ep"))
    info = site / "wanderpkg-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: wanderpkg\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[autosearch.methods]\nahead-ep = wanderpkg:METHOD\n")
    out = tmp_path / "ep"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), str(REPO)]), OMP_NUM_THREADS="1")
    code = "import sys; from cli import app; sys.argv = ['autosearch'] + sys.argv[1:]; app()"
    r = subprocess.run([sys.executable, "-c", code, "eval", "--method", "ahead-ep", "--worlds", str(bank),
                        "--episodes", "1", "--max-steps", "5", "--envs", "1", "--out", str(out), "--threads", "1"],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    src = json.loads((out / "manifest.json").read_text())["method_source"]
    assert src["loaded_by"] == "entry point ahead-ep = wanderpkg:METHOD"
    assert src["file"] == str((site / "wanderpkg" / "__init__.py").resolve())


def test_plugin_mistakes_are_one_line(registry, bank, tmp_path):
    base = ["eval", "--worlds", str(bank), "--out", str(tmp_path / "x")]
    one_line_error(runner.invoke(app, [*base, "--plugin", str(tmp_path / "none.py")]), "no such file")
    one_line_error(runner.invoke(app, [*base, "--plugin", "no_such_module_here"]), "failed to import")
    bad = tmp_path / "bad.py"
    bad.write_text("raise RuntimeError('boom')\n")
    one_line_error(runner.invoke(app, [*base, "--plugin", str(bad)]), "failed to import (RuntimeError: boom)")
    clash = tmp_path / "clash.py"
    clash.write_text(PLUGIN.format(name="random") + "register(METHOD)\n")
    one_line_error(runner.invoke(app, [*base, "--plugin", str(clash)]), "method 'random' is already registered")
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("kwargs, message", [
    ({"name": ""}, "method name ''"),
    ({"name": "two\nlines"}, "method name"),
    ({"name": "[b]x"}, "method name"),
    ({"name": 7}, "method name 7"),
    ({"summary": "a\nb"}, "summary must be one printable line"),
    ({"builder": None}, "builder None must name a function"),
    ({"builder": "no_colon"}, "must name a function as 'module:function'"),
    ({"checker": "x:"}, "checker 'x:'"),
])
def test_register_refuses_what_could_not_be_run_or_shown(registry, kwargs, message):
    args = {"name": "ok-name", "summary": "fine", "builder": "m:f", **kwargs}
    with pytest.raises(AutosearchError, match=message.replace("[", r"\[")):
        methods.register(methods.Method(**args))
    with pytest.raises(AutosearchError, match="takes a toolkit.methods.Method"):
        methods.register(None)
