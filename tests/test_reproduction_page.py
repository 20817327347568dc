"""The numbers of docs/reproduction.md and docs/dispersion.md are what the kept ensemble computes: every block
marked with a ``saltation campaign`` command (campaign/docblocks.py) is exactly what that command prints now
from the records in results/ alone (copied apart from any local outputs or summary.nc, as a fresh clone has
them)."""

import shutil
from pathlib import Path

import pytest

from saltation.campaign.cli import run_campaign_command as run
from saltation.campaign.docblocks import blocks, regenerate, update_page
from saltation.core.errors import SceneError

ROOT = Path(__file__).resolve().parents[1]
PAGES = ("docs/reproduction.md", "docs/dispersion.md")


@pytest.fixture(scope="module")
def kept(tmp_path_factory):
    """A folder with results/<campaign>/{campaign.json, records/} only."""
    root = tmp_path_factory.mktemp("clone")
    for folder in sorted((ROOT / "results").iterdir()):
        if (folder / "campaign.json").is_file():
            (root / "results" / folder.name).mkdir(parents=True)
            shutil.copy2(folder / "campaign.json", root / "results" / folder.name / "campaign.json")
            if (folder / "records").is_dir():
                shutil.copytree(folder / "records", root / "results" / folder.name / "records")
    return root


@pytest.mark.parametrize("page", PAGES)
def test_the_pages_numbers_are_what_the_kept_records_compute(page, kept, monkeypatch):
    text = (ROOT / page).read_text()
    found = blocks(text)
    assert found, f"{page} has no block made by a saltation campaign command"
    monkeypatch.chdir(kept)
    new, changed = regenerate(text, run)
    assert changed == [], f"{page}: regenerate with `saltation campaign doc-blocks {page}` ({changed})"
    assert new == text


def test_blocks_are_rewritten_and_checked(tmp_path, kept, monkeypatch):
    monkeypatch.chdir(kept)
    page = tmp_path / "page.md"
    page.write_text("# a page\n\n<!-- saltation campaign tables results/paper -->\nstale\n<!-- end -->\n\nafter\n")
    assert update_page(page, run, check=True) == ["tables results/paper"]
    assert "stale" in page.read_text()  # --check changes nothing
    assert update_page(page, run) == ["tables results/paper"]
    text = page.read_text()
    assert "stale" not in text and "| sigma_phi" in text and text.endswith("<!-- end -->\n\nafter\n")
    assert update_page(page, run, check=True) == []
    page.write_text("<!-- saltation campaign run paper -o x -->\n<!-- end -->\n")
    with pytest.raises(SceneError, match="read-only"):
        update_page(page, run)
    page.write_text("<!-- saltation campaign tables results/paper -->\nno end\n")
    with pytest.raises(SceneError, match="no '<!-- end -->'"):
        update_page(page, run)
