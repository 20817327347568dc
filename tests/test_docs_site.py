"""The documentation site (mkdocs.yml) builds in strict mode, with every page of its nav and the tutorial's pictures.

Needs the ``docs`` extra (mkdocs-material, mkdocstrings[python]); skipped without it. ``.ci/run``
installs the extra and runs this file after the main suite.
"""

import html
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

mkdocs_config = pytest.importorskip(
    "mkdocs.config", reason="mkdocs is not installed (python -m pip install '.[docs]')")
pytest.importorskip("mkdocstrings", reason="mkdocstrings is not installed (python -m pip install '.[docs]')")
pytest.importorskip("material", reason="mkdocs-material is not installed (python -m pip install '.[docs]')")

MAX_PICTURE_BYTES = 300_000
MAGIC = {".png": b"\x89PNG\r\n\x1a\n", ".gif": b"GIF8"}


def nav_pages(nav) -> list[str]:
    """The Markdown files a (nested) mkdocs nav names, in order."""
    pages = []
    for item in nav:
        value = next(iter(item.values())) if isinstance(item, dict) else item
        if isinstance(value, list):
            pages += nav_pages(value)
        elif isinstance(value, str) and value.endswith(".md"):
            pages.append(value)
    return pages


def built_page(site: Path, page: str) -> Path:
    """Where mkdocs writes a page with directory URLs: a/b.md -> a/b/index.html, a/index.md -> a/index.html."""
    stem = page[:-len(".md")]
    if stem == "index" or stem.endswith("/index"):
        return site / f"{stem}.html"
    return site / stem / "index.html"


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file",
                           str(ROOT / "mkdocs.yml"), "--site-dir", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stdout}\n{proc.stderr}"
    return out


@pytest.fixture(scope="module")
def config():
    return mkdocs_config.load_config(str(ROOT / "mkdocs.yml"))


def test_nav_names_the_required_pages(config):
    pages = nav_pages(config["nav"])
    assert len(pages) == len(set(pages)), "a page is in the nav twice"
    for page in ["index.md", "install.md", "tutorial.md", "physics.md", "scene.md", "output.md",
                 "architecture.md", "plugins.md", "campaigns.md", "visualisation.md", "performance.md",
                 "dependencies.md", "api/index.md"]:
        assert page in pages, f"{page} is not in the nav of mkdocs.yml"
    # every Markdown page of docs/ is reachable from the nav
    docs = ROOT / "docs"
    on_disk = {p.relative_to(docs).as_posix() for p in docs.rglob("*.md") if "_ext" not in p.parts}
    assert on_disk == set(pages), f"pages not in the nav: {sorted(on_disk - set(pages))}; " \
                                  f"nav entries without a file: {sorted(set(pages) - on_disk)}"


def test_every_nav_page_is_built(site, config):
    for page in nav_pages(config["nav"]):
        out = built_page(site, page)
        assert out.is_file(), f"{page} was not built ({out.relative_to(site)} missing)"
        text = out.read_text(encoding="utf-8")
        assert "<h1" in text, f"{page} has no title"


def test_api_reference_renders_the_docstrings(site):
    text = (site / "api" / "index.html").read_text(encoding="utf-8")
    for name in ["saltation.scene.loader.load_scene", "saltation.engine.simulation.Simulation",
                 "saltation.engine.coupler.Coupler"]:
        assert f'id="{name}"' in text, f"{name} is not documented in api/index.md"
    laws = (site / "api" / "laws" / "index.html").read_text(encoding="utf-8")
    for name in ["saltation.laws.contact.ContactLaw", "saltation.laws.contact.LinearSpringDashpot",
                 "saltation.laws.drag.DragLaw", "saltation.laws.drag.Duran2012Drag",
                 "saltation.laws.flow.FlowModel", "saltation.laws.flow.MixingLengthFlow",
                 "saltation.laws.mixing.MixingLength", "saltation.laws.mixing.Duran2012MixingLength",
                 "saltation.laws.sizes.SizeDistribution", "saltation.laws.sizes.LogNormalPhi"]:
        assert f'id="{name}"' in laws, f"{name} is not documented in api/laws.md"
    # a docstring's own words reach the page
    assert "Linear spring with viscous normal and tangential damping" in laws
    for page, name in [("integrators", "saltation.kernels.integrators.PositionVerlet"),
                       ("observe", "saltation.observe.observers.ProfileRecorder"),
                       ("observe", "saltation.observe.triggers.Periodic"),
                       ("campaign", "saltation.campaign.spec.load_campaign")]:
        assert f'id="{name}"' in (site / "api" / page / "index.html").read_text(encoding="utf-8"), name


def test_doctest_examples_render_as_code(site):
    """A ``>>>`` example is a code block, not a nested block quote (docs/_ext/doctest_blocks.py)."""
    text = (site / "api" / "index.html").read_text(encoding="utf-8")
    code = re.findall(r"<pre.*?</pre>", text, flags=re.S)
    assert any("load_scene" in html.unescape(re.sub(r"<[^>]+>", "", block)) for block in code)
    for page in (site / "api").rglob("index.html"):
        body = page.read_text(encoding="utf-8")
        assert not re.search(r"<blockquote>\s*<blockquote>", body), f"{page}: a doctest rendered as quotes"
        assert ":class:`" not in body and ":func:`" not in body, f"{page}: a raw reST role"


def test_tutorial_pictures_exist(site):
    text = (site / "tutorial" / "index.html").read_text(encoding="utf-8")
    sources = re.findall(r'<img[^>]*src="([^"]+)"', text)
    assert len(sources) >= 4, f"the tutorial shows {len(sources)} pictures"
    for src in sources:
        built = (site / "tutorial" / src).resolve()
        assert built.is_file(), f"tutorial picture {src} is not in the site"
        committed = ROOT / "docs" / built.relative_to(site.resolve())
        assert committed.is_file(), f"{committed} is not in docs/"
        data = committed.read_bytes()
        assert len(data) < MAX_PICTURE_BYTES, f"{committed.name} is {len(data)} bytes"
        assert data.startswith(MAGIC[committed.suffix]), f"{committed.name} is not a {committed.suffix} file"
    names = {Path(s).name for s in sources}
    assert {"wind_speed.png", "flux.png"} <= names


def test_doctest_block_rewriting():
    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    try:
        from doctest_blocks import fence_doctests
    finally:
        sys.path.remove(str(ROOT / "docs" / "_ext"))
    text = ("Load it, see :class:`~saltation.core.errors.SceneError`.\n\nExample\n-------\n"
            ">>> 1 + 1\n2\n\nRun it::\n\n    run()\n")
    out = fence_doctests(text)
    assert "`SceneError`" in out and ":class:" not in out
    assert "**Example**" in out and "-------" not in out
    assert "```pycon\n>>> 1 + 1\n2\n```" in out
    assert "Run it:\n\n    run()" in out
