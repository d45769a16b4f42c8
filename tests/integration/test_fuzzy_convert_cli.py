"""The installed ``certify`` and ``fuzzy_convert`` executables (colcon install space)."""

import os
import subprocess

import pytest
from quad_control.fuzzy import default_fuzzy_file, load_fuzzy_controller_file

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FROM_REST = os.path.join(REPO, 'quad_control', 'config', 'fuzzy_lyapunov_from_rest.yaml')


def _run(exe, *args):
    return subprocess.run([exe, *map(str, args)], capture_output=True, text=True, timeout=120)


def test_certify_runs_from_the_install(install_exe, tmp_path):
    exe = install_exe('quad_control', 'certify')
    out = _run(exe, FROM_REST, '--cells', 20, '--json', tmp_path / 'c.json')
    assert out.returncode == 0, out.stderr
    assert out.stdout.count('asymptotically stable') == 3
    assert (tmp_path / 'c.json').stat().st_size > 0
    bad = _run(exe, tmp_path / 'missing.yaml')
    assert bad.returncode == 2 and bad.stderr.count('\n') == 1


def test_fuzzy_convert_round_trip_from_the_install(install_exe, tmp_path):
    exe = install_exe('quad_control', 'fuzzy_convert')
    for kind in ('fll', 'fis'):
        out = _run(exe, 'export', default_fuzzy_file(), tmp_path / kind, '--format', kind)
        assert out.returncode == 0, out.stderr
        files = [tmp_path / kind / f'{axis}.{kind}' for axis in ('roll', 'pitch', 'yaw')]
        assert out.stdout.split() == [str(f) for f in files]
        target = tmp_path / f'back_{kind}.yaml'
        out = _run(exe, 'import', *files, '-o', target)
        assert out.returncode == 0, out.stderr
        back = load_fuzzy_controller_file(target)
        paper = load_fuzzy_controller_file(default_fuzzy_file())
        for axis in paper:
            for e, d in ((0.3, 0.2), (-0.7, 0.05), (0.01, -0.9), (0.2, 0.0)):
                assert back[axis].evaluate(e, d) == paper[axis].evaluate(e, d)
    again = _run(exe, 'import', *files, '-o', target)
    assert again.returncode == 2 and 'exists' in again.stderr


def test_fuzzy_convert_refuses_a_bad_file_in_one_line(install_exe, tmp_path):
    exe = install_exe('quad_control', 'fuzzy_convert')
    out = _run(exe, 'export', FROM_REST, tmp_path, '--system', 'roll')
    assert out.returncode == 0, out.stderr
    text = (tmp_path / 'roll.fll').read_text()
    secret = 'TopSecretValue' * 5
    bad = tmp_path / 'bad.fll'
    bad.write_text(text.replace('Triangle', secret, 1))
    result = _run(exe, 'import', bad, '-o', tmp_path / 'out.yaml')
    assert result.returncode == 2
    assert result.stderr.count('\n') == 1 and 'FLL line 6: term type <str>' in result.stderr
    assert secret not in result.stderr and not (tmp_path / 'out.yaml').exists()
    usage = _run(exe, 'convert')
    assert usage.returncode == 2 and usage.stderr.startswith('fuzzy_convert: error:')
    assert usage.stderr.count('\n') == 1


@pytest.mark.parametrize('name', ['paper_roll_step_fuzzy_from_rest.yaml',
                                  'paper_tracking_fuzzy_from_rest.yaml'])
def test_scenarios_select_the_from_rest_file(name):
    from quad_control.simulation.scenario import load_scenario
    assert load_scenario(os.path.join(REPO, 'scenarios', name)).fuzzy_file == FROM_REST
