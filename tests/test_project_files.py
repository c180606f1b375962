"""``LICENSE``, ``CITATION.cff`` and ``CHANGELOG.md``: present, well formed, consistent
with ``pyproject.toml``, the package version and the report's reference data.

``CITATION.cff`` is checked against the structure of CFF 1.2.0 (the required keys, the
allowed keys of the file, of a reference and of a person or entity, the reference types
used); no CFF validator is a dependency of the project.
"""

from __future__ import annotations

import re
from pathlib import Path

import tomllib
import yaml

ROOT = Path(__file__).resolve().parents[1]

#: CFF 1.2.0: the keys of the file, of a reference, of a person and of an entity
CFF_KEYS = {"abstract", "authors", "cff-version", "commit", "contact", "date-released",
            "doi", "identifiers", "keywords", "license", "license-url", "message",
            "preferred-citation", "references", "repository", "repository-artifact",
            "repository-code", "title", "type", "url", "version"}
CFF_REQUIRED = {"cff-version", "message", "title", "authors"}
REFERENCE_KEYS = {
    "abbreviation", "abstract", "authors", "collection-doi", "collection-title",
    "collection-type", "commit", "conference", "contact", "copyright", "data-type",
    "database", "database-provider", "date-accessed", "date-downloaded", "date-published",
    "date-released", "department", "doi", "edition", "editors", "editors-series", "end",
    "entry", "filename", "format", "identifiers", "institution", "isbn", "issn", "issue",
    "issue-date", "issue-title", "journal", "keywords", "languages", "license",
    "license-url", "loc-end", "loc-start", "location", "medium", "month", "nihmsid",
    "notes", "number", "number-volumes", "pages", "patent-states", "pmcid", "publisher",
    "recipients", "repository", "repository-artifact", "repository-code", "scope",
    "section", "senders", "start", "status", "term", "thesis-type", "title", "translators",
    "type", "url", "version", "volume", "volume-title", "year", "year-original"}
REFERENCE_REQUIRED = {"authors", "title", "type"}
PERSON_KEYS = {"address", "affiliation", "alias", "city", "country", "email",
               "family-names", "fax", "given-names", "name-particle", "name-suffix",
               "orcid", "post-code", "region", "tel", "website"}
ENTITY_KEYS = {"address", "alias", "city", "country", "date-end", "date-start", "email",
               "fax", "location", "name", "orcid", "post-code", "region", "tel", "website"}


def cff_problems(cff: dict) -> list[str]:
    """Where ``cff`` departs from the CFF 1.2.0 structure (empty: it does not)."""
    out = []

    def agents(where, items):
        if not isinstance(items, list) or not items:
            out.append(f"{where}: expected a non-empty list")
            return
        for a in items:
            keys = set(a) if isinstance(a, dict) else set()
            if not keys or not (keys <= PERSON_KEYS or ("name" in keys and keys <= ENTITY_KEYS)):
                out.append(f"{where}: {a!r} is neither a person nor an entity")

    if cff.get("cff-version") != "1.2.0":
        out.append(f"cff-version: expected '1.2.0', got {cff.get('cff-version')!r}")
    out += [f"missing key {k}" for k in sorted(CFF_REQUIRED - set(cff))]
    out += [f"unknown key {k}" for k in sorted(set(cff) - CFF_KEYS)]
    if cff.get("type", "software") not in ("software", "dataset"):
        out.append(f"type: expected software or dataset, got {cff['type']!r}")
    agents("authors", cff.get("authors"))
    for k, ref in enumerate(cff.get("references", [])):
        out += [f"references[{k}]: missing key {m}" for m in sorted(REFERENCE_REQUIRED - set(ref))]
        out += [f"references[{k}]: unknown key {m}" for m in sorted(set(ref) - REFERENCE_KEYS)]
        agents(f"references[{k}].authors", ref.get("authors"))
        for key in ("institution", "publisher"):
            if key in ref and not (isinstance(ref[key], dict) and "name" in ref[key]
                                   and set(ref[key]) <= ENTITY_KEYS):
                out.append(f"references[{k}].{key}: expected an entity")
        if "month" in ref and ref["month"] not in range(1, 13):
            out.append(f"references[{k}].month: expected 1..12")
    return out


def _cff() -> dict:
    return yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))


def test_citation_is_cff_1_2_0():
    assert cff_problems(_cff()) == []


def test_the_cff_check_can_fail():
    cff = _cff()
    assert cff_problems({**cff, "cff-version": "1.1.0"})
    assert cff_problems({k: v for k, v in cff.items() if k != "message"})
    assert cff_problems({**cff, "autors": cff["authors"]})
    bad = [{**cff["references"][0], "journl": "x"}]
    assert cff_problems({**cff, "references": bad})
    assert cff_problems({**cff, "authors": [{"nmae": "x"}]})


def test_citation_names_the_toolkit_and_the_report():
    """The toolkit's version and licence are pyproject's and the package's; the reference
    is the report as ``imsc_opt/data/cr3760.toml`` records it."""
    from imsc_opt.reference import table
    from imsc_opt.version import __version__

    cff = _cff()
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert str(cff["version"]) == __version__ == project["version"]
    assert cff["license"] == project["license"]["text"]
    report = table("report")
    [ref] = cff["references"]
    assert ref["title"] == report["title"] and ref["number"] == report["number"]
    assert ref["year"] == report["year"] and ref["month"] == report["month"]
    assert [f"{a['given-names']} {a['family-names']}" for a in ref["authors"]] == (
        report["authors"])
    assert report["grant"] in ref["notes"] and report["ntrs_id"] in ref["url"]


def test_license_is_the_declared_one():
    """``LICENSE`` is the MIT licence that pyproject declares, for the imsc_opt
    developers."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == {"text": "MIT"}
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("MIT License\n")
    assert re.search(r"^Copyright \(c\) \d{4} the imsc_opt developers$", text, re.M)
    assert "Permission is hereby granted, free of charge" in text
    assert 'THE SOFTWARE IS PROVIDED "AS IS"' in text


def test_changelog_has_an_unreleased_section_and_the_deprecations():
    text = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert "Keep a Changelog" in text
    sections = re.findall(r"^## \[([^\]]+)\]", text, re.M)
    assert sections and sections[0] == "Unreleased"
    unreleased = text.split("## [Unreleased]", 1)[1].split("\n## ", 1)[0]
    assert "### Added" in unreleased and "### Deprecated" in unreleased
    deprecated = unreleased.split("### Deprecated", 1)[1]
    assert "imsc_opt.transcribe" in deprecated and "imsc_opt.optimum" in deprecated
    assert "DeprecationWarning" in deprecated
    # every subcommand is listed among the capabilities
    from imsc_opt.cli import build_parser

    sub = next(a for a in build_parser()._actions
               if a.__class__.__name__ == "_SubParsersAction")
    missing = [n for n in sub.choices if f"`imsc-opt {n}`" not in unreleased]
    assert not missing, missing
