"""The public API documents itself: every public function, class, method and property carries a numpydoc
docstring with an ``Examples`` section (run by ``--doctest-modules``, see pyproject) and documents every
parameter of its signature in ``Parameters`` (a dataclass's fields may be documented in ``Attributes``).
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import inspect
import pkgutil
import re

import flexrobot

#: The CLI's command functions (``cmd_*`` in this module) are exempt: the CLI's interface is its ``--help``,
#: which tests/test_cli.py exercises; ``main`` is documented like any other function.
CLI_MODULE = "flexrobot.cli"

_SECTION_UNDERLINE = re.compile(r"^-{3,}\s*$")


def sections(doc: str) -> dict:
    """Numpydoc sections of a cleaned docstring: ``{title: [lines]}`` ("Name" over a line of dashes)."""
    lines = doc.splitlines()
    found, title = {}, None
    for i, line in enumerate(lines):
        if i + 1 < len(lines) and line.strip() and _SECTION_UNDERLINE.match(lines[i + 1]) \
                and len(lines[i + 1].strip()) >= len(line.strip()) - 1 and not line.startswith(" "):
            title = line.strip()
            found[title] = []
            continue
        if title is not None and not _SECTION_UNDERLINE.match(line):
            found[title].append(line)
    return found


def documented_names(section_lines) -> set:
    """Names declared in a Parameters/Attributes section: unindented "name : type" or "a, b : type" lines."""
    names = set()
    for line in section_lines:
        if not line.strip() or line[0].isspace():
            continue
        head = line.split(" : ")[0] if " : " in line else line.rstrip(":")
        names.update(part.strip() for part in head.split(","))
    return names


def signature_names(obj) -> list:
    """Parameter names to document, as numpydoc writes them (``*args``, ``**kwargs``), self/cls excluded.

    A protocol class (``typing.Protocol``) is never instantiated: only its methods have parameters.
    """
    if inspect.isclass(obj) and getattr(obj, "_is_protocol", False):
        return []
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return []
    names = []
    for p in sig.parameters.values():
        if p.name in ("self", "cls"):
            continue
        prefix = {p.VAR_POSITIONAL: "*", p.VAR_KEYWORD: "**"}.get(p.kind, "")
        names.append(prefix + p.name)
    return names


def public_objects():
    """(qualified name, object, kind) of every public function, class, method and property in the package."""
    for info in pkgutil.walk_packages(flexrobot.__path__, prefix="flexrobot."):
        name = info.name
        if any(part.startswith("_") for part in name.split(".")):
            continue
        module = importlib.import_module(name)
        for attr, obj in sorted(vars(module).items()):
            if attr.startswith("_") or getattr(obj, "__module__", None) != name:
                continue
            if name == CLI_MODULE and attr.startswith("cmd_"):
                continue
            qual = f"{name}.{attr}"
            if inspect.isclass(obj):
                yield qual, obj, "class"
                for m_name, member in sorted(vars(obj).items()):
                    if m_name.startswith("_"):
                        continue
                    if isinstance(member, (property, functools.cached_property)):
                        yield f"{qual}.{m_name}", member, "property"
                    elif isinstance(member, (staticmethod, classmethod)):
                        yield f"{qual}.{m_name}", member.__func__, "method"
                    elif inspect.isfunction(member):
                        yield f"{qual}.{m_name}", member, "method"
            elif inspect.isfunction(obj):
                yield qual, obj, "function"


def problems(obj, kind: str) -> list:
    """What is missing from one object's docstring (empty if nothing)."""
    if kind == "property":
        obj = obj.fget if isinstance(obj, property) else obj.func
    doc = inspect.getdoc(obj)
    if kind == "class" and obj.__doc__ is None:
        doc = None
    if not doc:
        return ["no docstring"]
    found = sections(doc)
    missing = [] if "Examples" in found else ["no Examples section"]
    if kind == "property":
        return missing
    documented = documented_names(found.get("Parameters", []))
    if kind == "class" and dataclasses.is_dataclass(obj):
        documented |= documented_names(found.get("Attributes", []))
    undocumented = [n for n in signature_names(obj) if n not in documented]
    if undocumented:
        missing.append("undocumented parameters " + ", ".join(undocumented))
    return missing


# The checker checks: a docstring of each kind it must reject and one it must accept.
def _good(a, b, *args, **kwargs):
    """Sum.

    Parameters
    ----------
    a, b : float
        Terms (m).
    *args : float
        More terms (m).
    **kwargs
        Ignored.

    Examples
    --------
    >>> _good(1, 2)
    3
    """
    return a + b


def _no_examples(a):
    """Identity.

    Parameters
    ----------
    a : float
        Anything.
    """
    return a


def _one_missing(a, b):
    """Product.

    Parameters
    ----------
    a : float
        A factor. b is mentioned here but not declared.

    Examples
    --------
    >>> _one_missing(2, 3)
    6
    """
    return a * b


def _bare(a):
    return a


def test_checker_accepts_a_complete_docstring_and_rejects_incomplete_ones():
    assert problems(_good, "function") == []
    assert problems(_no_examples, "function") == ["no Examples section"]
    assert problems(_one_missing, "function") == ["undocumented parameters b"]
    assert problems(_bare, "function") == ["no docstring"]


def test_walk_finds_the_public_api():
    names = {q for q, _, _ in public_objects()}
    assert "flexrobot.config.load_config" in names
    assert "flexrobot.runs.RunSpec" in names
    assert "flexrobot.cli.main" in names
    assert not any(".cmd_" in q for q in names)
    assert not any(q.rsplit(".", 1)[-1].startswith("_") for q in names)


def test_every_public_object_has_examples_and_documents_its_parameters():
    offenders = [f"{qual} ({kind}): {'; '.join(p)}"
                 for qual, obj, kind in public_objects() if (p := problems(obj, kind))]
    assert not offenders, f"{len(offenders)} public objects are not documented:\n" + "\n".join(offenders)
