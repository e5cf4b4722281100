"""docs/results.md is written by the tools: one named section replaced, every other byte kept."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from spm_control.tools import identify_proof, results_page
from spm_control.tools import study as study_tool
from spm_control.tools.results_page import ResultsPageError, replace_section, write_section

ROOT = Path(__file__).resolve().parents[1]
PAGE = ('# Results\n\nintro, with trailing blanks   \n\n<!-- results:bench -->\nold table\n'
        '<!-- /results:bench -->\n\n## hand-written\n\nno newline at the end')


def test_a_missing_section_is_appended_and_the_page_kept_before_it():
    new = replace_section(PAGE, 'study', 'table')
    assert new.startswith(PAGE)
    assert new[len(PAGE):] == '\n\n<!-- results:study -->\ntable\n<!-- /results:study -->\n'
    assert replace_section('', 'study', 'x') == ('<!-- results:study -->\nx\n'
                                                 '<!-- /results:study -->\n')


def test_a_section_is_replaced_between_its_markers_and_nothing_else_changes():
    new = replace_section(PAGE, 'bench', '| a | b |\n|---|---|\n\n\n')
    before, after = PAGE.split('old table\n')
    assert new == before + '| a | b |\n|---|---|\n' + after
    assert replace_section(new, 'bench', 'old table') == PAGE     # and back, byte for byte


def test_replacing_twice_gives_the_same_page():
    once = replace_section(PAGE, 'identify', 'x\ny')
    assert replace_section(once, 'identify', 'x\ny') == once


@pytest.mark.parametrize('page,why', [
    ('a\n<!-- results:bench -->\nb\n', 'exactly one'),
    ('a\n<!-- /results:bench -->\nb\n', 'exactly one'),
    ('<!-- results:bench -->\n<!-- /results:bench -->\n<!-- results:bench -->\n'
     '<!-- /results:bench -->\n', 'exactly one'),
    ('<!-- /results:bench -->\nx\n<!-- results:bench -->\n', 'comes before'),
])
def test_bad_markers_are_a_clear_error_and_the_file_is_left_alone(tmp_path, page, why):
    with pytest.raises(ResultsPageError, match=why):
        replace_section(page, 'bench', 'new')
    path = tmp_path / 'results.md'
    path.write_text(page)
    with pytest.raises(ResultsPageError, match=str(path)):
        write_section(path, 'bench', 'new')
    assert path.read_text() == page
    assert os.listdir(tmp_path) == ['results.md']


def test_a_bad_section_name_is_refused():
    with pytest.raises(ResultsPageError, match='section name'):
        replace_section(PAGE, 'Bench -->', 'x')


def test_write_section_creates_the_page_and_keeps_its_mode(tmp_path):
    path = tmp_path / 'results.md'
    write_section(path, 'bench', 'one')
    assert path.read_text() == '<!-- results:bench -->\none\n<!-- /results:bench -->\n'
    path.chmod(0o600)
    write_section(path, 'bench', 'two')
    assert 'two' in path.read_text() and 'one' not in path.read_text()
    assert path.stat().st_mode & 0o777 == 0o600
    assert os.listdir(tmp_path) == ['results.md']              # no temporary file left


def test_a_measurement_writes_machine_date_load_and_command(tmp_path):
    m = results_page.Measurement(command='study --quick', started=0.0, load_start=1.5,
                                 machine='2 CPUs (a CPU), x86_64')
    path = tmp_path / 'results.md'
    path.write_text('# Results\n')
    m.write(path, 'study', 'make study', '| t |\n|---|\n')
    text = path.read_text()
    assert text.startswith('# Results\n\n<!-- results:study -->\n## make study\n')
    for line in ('- machine: 2 CPUs (a CPU), x86_64', '- date: 1970-01-01 00:00 to ',
                 '- load (1-minute average): 1.5 at start, ', '- command: `study --quick`',
                 '| t |\n|---|\n<!-- /results:study -->\n'):
        assert line in text, line


def test_a_run_past_midnight_gives_the_end_its_date():
    m = results_page.Measurement(command='x', started=86400 - 60, load_start=None, machine='m')
    assert '- date: 1970-01-01 23:59 to 1970-01-02 00:01 UTC' in m.header('t', None, 86400 + 60)


def test_the_machine_names_the_cpus_and_their_model(tmp_path):
    info = tmp_path / 'cpuinfo'
    info.write_text('processor\t: 0\nmodel name\t: AMD EPYC 7B13\n')
    assert results_page.cpu_model(str(info)) == 'AMD EPYC 7B13'
    assert results_page.cpu_model(str(tmp_path / 'none')) is None
    assert f'{os.cpu_count()} CPUs' in results_page.machine()


def test_the_command_line_names_the_tool_and_its_options():
    assert results_page.command_line(['--out', 'a b'], 'study') == "study --out 'a b'"
    assert results_page.command_line([], 'study') == 'study'


def test_study_takes_results_page_and_writes_none_by_default(tmp_path):
    assert study_tool.parse_args(['--quick', '--out', str(tmp_path)]).results_page is None
    ns = study_tool.parse_args(['--quick', '--out', str(tmp_path), '--results-page',
                                str(tmp_path / 'r.md')])
    assert ns.results_page == str(tmp_path / 'r.md')


def test_a_page_with_bad_markers_stops_study_before_it_runs(tmp_path, capsys):
    page = tmp_path / 'r.md'
    page.write_text('<!-- results:study -->\n')
    with pytest.raises(SystemExit) as exc:
        study_tool.parse_args(['--quick', '--out', str(tmp_path), '--results-page', str(page)])
    assert exc.value.code == 2
    assert '--results-page' in capsys.readouterr().err


def test_identify_proof_takes_results_page(capsys):
    with pytest.raises(SystemExit) as exc:
        identify_proof.main(['--help'])
    assert exc.value.code == 0
    assert '--results-page PATH' in capsys.readouterr().out


def test_make_bench_takes_results_page():
    res = subprocess.run([sys.executable, str(ROOT / 'benchmarks' / 'run.py'), '--help'],
                         capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    assert '--results-page PATH' in res.stdout


@pytest.mark.skipif(shutil.which('make') is None, reason='no make')
def test_make_bench_study_and_identify_write_docs_results_md():
    dry = subprocess.run(['make', '-n', '-o', 'setup', '-C', str(ROOT), 'bench', 'study',
                          'identify', 'tune'], capture_output=True, text=True, timeout=60)
    assert dry.returncode == 0, dry.stderr
    tools = ('benchmarks/run.py', 'spm_control/study', 'spm_control/identify_proof',
             'spm_control/tune')
    for tool in tools:
        lines = [ln for ln in dry.stdout.splitlines() if tool + ' ' in ln]
        assert len(lines) == 1, (tool, dry.stdout)
        assert '--results-page docs/results.md' in lines[0], lines[0]


def test_docs_results_md_holds_the_sections_the_tools_write():
    text = (ROOT / 'docs' / 'results.md').read_text()
    for name in ('bench', 'study', 'identify', 'tune', 'tune-c4'):
        results_page.check_page(ROOT / 'docs' / 'results.md', name)
        assert f'<!-- results:{name} -->' in text, name
