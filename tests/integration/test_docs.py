"""The front door and the documentation site: the README is short and timeless, every Python example of
the README and of docs/ runs as written, the site builds with warnings as errors, and its generated
schema page holds every field of the scenario models with its unit and description."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
RECORDS = ROOT.parent / "shared" / "records"
sys.path.insert(0, str(DOCS / "_ext"))
import ttbsim_reference  # noqa: E402  (docs/_ext: the generators of the reference pages)

#: What the README must not hold: it is for users, not a laboratory notebook (measurements, with their
#: machine, date and commit, live on docs/benchmarks.md; history in CHANGELOG.md).
NOT_IN_README = {
    "a date": r"\b20\d\d-\d\d-\d\d\b",
    "a session": r"\bsessions?\b",
    "a host": r"\bhosts?\b|\bAVX|\bEPYC\b|\bZen\b",
    "an issue number": r"\bissues? \d+|#\d+\b",
    "a timing in microseconds": r"µs\b",
    "a file outside the repository": r"\.\./shared",
}


def _pages() -> list[Path]:
    return [ROOT / "README.md", *sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts
                                        and "generated" not in p.parts)]


def test_the_readme_is_two_screens_and_timeless() -> None:
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    found = {what: re.findall(pattern, text) for what, pattern in NOT_IN_README.items()}
    assert not any(found.values()), {k: v for k, v in found.items() if v}


def test_the_readme_check_would_catch_what_it_forbids() -> None:
    """The patterns above are alive: each matches the kind of line the README once held."""
    samples = {"a date": "on 2026-12-17", "a session": "in earlier sessions", "a host": "on the AVX2 host",
               "an issue number": "(issue 16)", "a timing in microseconds": "322 µs a step",
               "a file outside the repository": "`../shared/MODEL.md`"}
    for what, pattern in NOT_IN_README.items():
        assert re.search(pattern, samples[what]), what


def test_the_code_cites_the_documentation_not_the_workplace() -> None:
    """The model, the parameters and the product are stated in docs/, which the code cites; no file of the
    package, the tests or the scripts cites the workplace's specification files."""
    files = [p for d in ("src", "tests", "scripts") for p in (ROOT / d).rglob("*.py") if p.name != "test_docs.py"]
    assert len(files) > 50
    cited = [f"{p.relative_to(ROOT)}" for p in files
             if re.search(r"\b(MODEL|PARAMETERS|PRODUCT)\.md\b", p.read_text(encoding="utf-8"))]
    assert not cited
    for page in ("model.md", "parameters.md"):
        assert (DOCS / "explanation" / page).is_file()


def _examples(page: Path) -> str:
    return "\n".join(re.findall(r"```python\n(.*?)```", page.read_text(), re.S))


EXAMPLE_PAGES = [p for p in _pages() if _examples(p)]


@pytest.mark.parametrize("page", EXAMPLE_PAGES, ids=[str(p.relative_to(ROOT)) for p in EXAMPLE_PAGES])
def test_the_python_examples_run_as_written(page: Path, tmp_path: Path) -> None:
    """A page's Python blocks, one script, run from a folder where configs/ is the repository's (their
    paths are relative to the repository root); matplotlib draws off screen."""
    code = _examples(page)
    if "paper-sweep.toml" in code and not RECORDS.is_dir():
        pytest.skip("needs ../shared/records (the Kobe record)")
    (tmp_path / "configs").symlink_to(ROOT / "configs")
    script = tmp_path / "example.py"
    script.write_text(code)
    # the package this suite tests, also where PYTHONPATH names it relative to the folder the suite runs in
    path = os.pathsep.join(str(Path(p).resolve()) for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p)
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": path}
    done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "done" in done.stdout


def test_at_least_the_readme_and_the_python_how_to_have_examples() -> None:
    names = {str(p.relative_to(ROOT)) for p in EXAMPLE_PAGES}
    assert {"README.md", "docs/how-to/python.md"} <= names


def test_the_schema_page_has_every_field_with_its_unit_and_description() -> None:
    from pydantic import BaseModel

    from ttbsim.scenario.fields import models_in
    from ttbsim.scenario.schema import Scenario

    rows = {path: (unit, description) for path, _, _, unit, description in ttbsim_reference.schema_rows()}

    def leaves(model: type[BaseModel], prefix: str) -> list[tuple[str, str]]:
        out = []
        for name, field in model.model_fields.items():
            out.append((prefix + name, name))
            for sub in models_in(field.annotation):
                below = prefix + name + (".NAME." if name == "vehicles" else ".")
                out += leaves(sub, below)
        return out

    fields = dict(leaves(Scenario, ""))
    assert set(rows) == set(fields)
    assert len(rows) > 90
    for path, name in fields.items():
        unit, description = rows[path]
        assert description, f"{path} has no description"
        suffix = name.rsplit("_", 1)[-1]
        if suffix in ("s", "m", "g", "hz", "kmh", "pa", "kg", "n", "m2", "m4"):
            assert unit and unit != "-", f"{path}: a unit in the name, none on the page"
    page = ttbsim_reference.schema_markdown()
    assert "| `train.speed_kmh` | float | 300.0 | km/h | Constant running speed, at most 1500 km/h" in page
    assert "| `vehicles.NAME.secondary_stop.stiffness_n_per_m` |" in page


def test_the_site_builds_with_warnings_as_errors(tmp_path: Path) -> None:
    out = tmp_path / "html"
    done = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                           "-d", str(tmp_path / "doctrees"), str(DOCS), str(out)],
                          capture_output=True, text=True)
    assert done.returncode == 0, (done.stdout + done.stderr)[-4000:]
    for page in ("index", "reference/generated/cli", "reference/generated/schema", "reference/api",
                 "explanation/model", "benchmarks", "changelog"):
        assert (out / f"{page}.html").is_file(), page
    cli = (out / "reference/generated/cli.html").read_text()
    assert all(f"ttbsim {c}" in cli for c in ("run", "sweep", "report", "converge", "calibrate-spans"))
    api = (out / "reference/api.html").read_text()
    assert "ttbsim.run_sweep_file" in api and "ttbsim.fit_fragility" in api
