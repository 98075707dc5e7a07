"""Facts the code cites live in the repository (STYLE 14, issue 20): every ``docs/<page>.md``
named in the source, the tests or the scenario files exists, and every ``docs/design_basis.md §N``
names a section that page has."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCES = [p for d in ('hfd_control', 'hfd_sim', 'test') for p in (ROOT / d).rglob('*.py')] + \
    sorted((ROOT / 'config').rglob('*.yaml'))
PAGE = re.compile(r'docs/([a-z0-9_]+)\.md')
SECTION = re.compile(r'docs/design_basis\.md §(\d+)')


def _cited():
    for path in SOURCES:
        text = path.read_text(encoding='utf-8')
        for m in PAGE.finditer(text):
            if 'rosbag2 ``' not in text[max(0, m.start() - 12):m.start()]:   # rosbag2's docs/
                yield path, m.group(1), None
        for m in SECTION.finditer(text):
            yield path, 'design_basis', int(m.group(1))


def test_every_cited_docs_page_and_section_exists():
    basis = (ROOT / 'docs' / 'design_basis.md').read_text()
    sections = {int(n) for n in re.findall(r'^## (\d+)\. ', basis, flags=re.M)}
    assert sections == {1, 3, 4, 5, 6, 7}
    missing = [f'{path.relative_to(ROOT)}: docs/{page}.md' + (f' §{sec}' if sec else '')
               for path, page, sec in _cited()
               if not (ROOT / 'docs' / f'{page}.md').is_file()
               or (sec is not None and sec not in sections)]
    assert not missing, missing
    assert sum(1 for _ in _cited()) >= 40        # the citations moved from the spec (issue 20)


#: files other helpers were editing when the spec citations were replaced (issue 18 review):
#: their remaining spec citations go with their own branches
SPEC_CITATIONS_LEFT = {'hfd_control/nodes/time_owner.py', 'hfd_control/nodes/intra_process.py',
                       'docs/realtime_chain.md'}


def test_no_citation_of_the_spec_outside_the_repository():
    # /work/shared/SPEC.md is not in the repository: code, tests and docs cite
    # docs/design_basis.md §N instead
    needle = 'SPEC' + ' §'
    found = sorted(str(p.relative_to(ROOT))
                   for d in ('hfd_control', 'hfd_sim', 'test', 'docs')
                   for p in (ROOT / d).rglob('*') if p.suffix in ('.py', '.md', '.yaml')
                   and needle in p.read_text(encoding='utf-8'))
    assert set(found) <= SPEC_CITATIONS_LEFT, sorted(set(found) - SPEC_CITATIONS_LEFT)
