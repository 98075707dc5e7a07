"""`colcon build` of a clean copy of the package gives the ROS 2 install layout (issue 3).

colcon-core + colcon-ros from PyPI (requirements.txt). The copy holds the files git would check
out (tracked and not ignored), built in a temporary directory with ``--base-paths``.
"""
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
EXECUTABLES = ['trajectory', 'controller', 'allocator', 'saturation', 'plant_sim', 'recorder',
               'player']


def _checkout_copy(dest: Path) -> None:
    files = subprocess.run(['git', 'ls-files', '-co', '--exclude-standard', '-z'], cwd=REPO,
                           check=True, capture_output=True).stdout.decode().split('\0')
    for rel in filter(None, files):
        src = REPO / rel
        if rel.startswith('bags/') or not src.is_file():
            continue
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(src.read_bytes())


def test_colcon_build_gives_executables_and_ament_index(tmp_path):
    src = tmp_path / 'src' / 'hfd_control'
    _checkout_copy(src)
    colcon = Path(sys.executable).parent / 'colcon'
    assert colcon.exists(), 'colcon is installed by requirements.txt (colcon-core, colcon-ros)'
    env = dict(os.environ, PATH=f'{colcon.parent}{os.pathsep}{os.environ.get("PATH", "")}')
    env.pop('PYTHONPATH', None)
    build = subprocess.run([str(colcon), 'build', '--base-paths', str(tmp_path / 'src'),
                            '--build-base', str(tmp_path / 'build'),
                            '--install-base', str(tmp_path / 'install')],
                           cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    prefix = tmp_path / 'install' / 'hfd_control'
    lib = prefix / 'lib' / 'hfd_control'
    for exe in EXECUTABLES:
        assert (lib / exe).is_file() and os.access(lib / exe, os.X_OK), exe
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' /
            'hfd_control').is_file()
    assert (prefix / 'share' / 'hfd_control' / 'config' / 'hfd.yaml').is_file()
    assert (prefix / 'share' / 'hfd_control' / 'package.xml').is_file()
    # the installed allocator answers --help from the installed copy of the package
    site = next((prefix / 'lib').glob('python3*/site-packages'))
    # every package of the source is installed (a folder without __init__.py is not found by
    # find_packages: hfd_control.bag was missing from the install before issue 20)
    for module in ('hfd_control/bag/writer.py', 'hfd_control/runs/samples.py',
                   'hfd_control/contract/__init__.py', 'hfd_control/contract/codec.py',
                   'hfd_control/nodes/recorder.py', 'hfd_control/plant_kinds.py'):
        assert (site / module).is_file(), f'{module} not installed'
    run_env = dict(env, PYTHONPATH=str(site), AMENT_PREFIX_PATH=str(prefix))
    out = subprocess.run([str(lib / 'allocator'), '--help'], cwd=tmp_path, env=run_env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert 'max_stamp_age_s' in out.stdout and '/hfd/allocation' in out.stdout
