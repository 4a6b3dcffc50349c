"""Every published table and comparison is what its command writes from docs/results/runs.csv."""

import pathlib

from rtmr.results.scripts import load_script

ROOT = pathlib.Path(__file__).resolve().parents[1]


def load_pages():
    return load_script(ROOT / "docs" / "results" / "pages.py", "pages")


def test_every_published_page_is_what_its_command_writes(monkeypatch):
    pages = load_pages()
    monkeypatch.chdir(ROOT)
    assert pages.check() == []
    listed = {p for p, _ in pages.PAGES} | set(pages.SCRIPTS) | set(pages.UNBACKED)
    tables = {str(p.relative_to(ROOT)) for p in (ROOT / "docs" / "results").glob("**/*.md")
              if p.name == "table.md" or "against" in p.name or "_to_" in p.name or p.name.startswith("rule2_")}
    assert tables <= listed, sorted(tables - listed)  # no page outside the list, so none can drift


def test_a_changed_row_makes_its_pages_differ(monkeypatch, tmp_path):
    pages = load_pages()
    monkeypatch.chdir(ROOT)
    runs = (ROOT / pages.RUNS).read_text().splitlines()
    header = runs[0].split(",")
    success, collision, timeout = (header.index(c) for c in ("success_rate", "collision_rate", "timeout_rate"))
    i = next(i for i, line in enumerate(runs) if line.startswith("Warehouse-v2,{},medium,{},full,0,"))
    cells = runs[i].split(",")
    cells[success], cells[collision] = "0.5", str(1 - 0.5 - float(cells[timeout]))
    runs[i] = ",".join(cells)
    changed = tmp_path / "runs.csv"
    changed.write_text("\n".join(runs) + "\n")
    page, command = next((p, c) for p, c in pages.PAGES if p.endswith("v2-joined/against_full.md"))
    pages.run(command.replace(pages.RUNS, str(changed)), tmp_path)
    assert (tmp_path / page).read_text() != (ROOT / page).read_text()


def test_the_readme_status_table_is_the_generated_one():
    status = (ROOT / "docs" / "results" / "status.md").read_text()
    readme = (ROOT / "README.md").read_text()
    assert status.strip() in readme
    assert readme.index("## Status") < readme.index(status.strip()) < readme.index("## Benchmarks")
    section = readme[readme.index("## Status"):readme.index("## Benchmarks")]
    assert len([line for line in section.splitlines()[1:] if line.strip()]) <= 15
