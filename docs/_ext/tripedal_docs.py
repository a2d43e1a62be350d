"""Sphinx extension of the tripedal documentation, generated from the installed package at build time.

``.. tripedal-module:: tripedal.model`` documents a module with every public name it defines: the
entries of its ``__all__`` (or, without one, the classes and functions it defines), and its
public constants (upper-case names assigned in it). Names a package only re-exports are listed
with a link to the page that documents them.

``.. tripedal-cli::`` writes the command-line reference from ``tripedal.cli.build_parser()``: the
usage and every option (with its unit and default, as ``--help`` prints them) of each subcommand.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import pkgutil
import re
from typing import Any

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.application import Sphinx
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

PACKAGE = "tripedal"


def public_modules() -> list[str]:
    """Every public module of the package: no part of its name starts with an underscore."""
    package = importlib.import_module(PACKAGE)
    names = [m.name for m in pkgutil.walk_packages(package.__path__, PACKAGE + ".")]
    return [PACKAGE, *sorted(n for n in names if not any(part.startswith("_") for part in n.split(".")))]


def _assigned(module: Any, name: str) -> bool:
    """True if ``module``'s source assigns ``name`` at the top level (a constant defined there)."""
    try:
        source = inspect.getsource(module)
    except (OSError, TypeError):
        return False
    return re.search(rf"^{re.escape(name)}\s*[:=]", source, flags=re.M) is not None


def public_names(module_name: str) -> list[str]:
    """The public names of a module: its ``__all__`` (without one, the classes and functions it
    defines that do not start with an underscore), then its public constants, without dunders."""
    module = importlib.import_module(module_name)
    listed = getattr(module, "__all__", None)
    if listed is None:
        listed = [k for k, v in vars(module).items() if not k.startswith("_") and getattr(v, "__module__", None) == module_name]
    constants = [k for k, v in vars(module).items() if k.isupper() and not k.startswith("_") and not inspect.ismodule(v) and _assigned(module, k)]
    return [k for k in dict.fromkeys([*listed, *constants]) if not (k.startswith("__") and k.endswith("__"))]


def _is_code(value: Any) -> bool:
    """A class or function (also one wrapped, e.g. by ``functools.lru_cache``): it knows its module."""
    return inspect.isclass(value) or (callable(value) and inspect.isfunction(inspect.unwrap(value)))


def defined_in(module_name: str, name: str) -> bool:
    """True if ``name`` of the module is defined there (not imported from another module)."""
    module = importlib.import_module(module_name)
    value = getattr(module, name)
    if _is_code(value):
        return bool(value.__module__ == module_name)
    return _assigned(module, name)


def home(module_name: str, name: str) -> str:
    """The full name under which ``name`` of the module is documented: where it is defined."""
    value = getattr(importlib.import_module(module_name), name)
    if _is_code(value):
        return f"{value.__module__}.{value.__qualname__}"
    for other in public_modules():
        if name in vars(importlib.import_module(other)) and getattr(importlib.import_module(other), name) is value and defined_in(other, name):
            return f"{other}.{name}"
    return f"{module_name}.{name}"


def _parse(directive: SphinxDirective, lines: list[str]) -> list[nodes.Node]:
    node = nodes.section()
    node.document = directive.state.document
    nested_parse_with_titles(directive.state, StringList(lines, source=directive.get_source_info()[0]), node)
    return list(node.children)


class ModuleDirective(SphinxDirective):
    """``.. tripedal-module:: NAME``: the module with every public name it defines."""

    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        name = self.arguments[0]
        names = public_names(name)
        own = [k for k in names if defined_in(name, k)]
        lines = [f".. automodule:: {name}"]
        lines.append(f"   :members: {', '.join(own)}" if own else "   :no-members:")
        elsewhere = [k for k in names if k not in own]
        if elsewhere:
            lines += ["", f"Also importable from ``{name}`` (documented where they are defined):", ""]
            lines += [f"- :py:obj:`{name}.{k} <{home(name, k)}>`" for k in elsewhere]
        return _parse(self, lines)


def _escape(text: str) -> str:
    """Plain text for reST: no character starts markup."""
    return re.sub(r"([\\`*_|])", r"\\\1", text)


def _sentence(text: str) -> str:
    return text[:1].upper() + text[1:]


def _help(action: argparse.Action, prog: str) -> str:
    """An option's help as ``--help`` prints it (``%(default)s`` and the like expanded)."""
    if not action.help:
        return ""
    params = {k: v for k, v in vars(action).items() if v is not argparse.SUPPRESS}
    params["prog"] = prog
    for k, v in list(params.items()):
        if hasattr(v, "__name__"):
            params[k] = v.__name__
    if params.get("choices") is not None:
        params["choices"] = ", ".join(str(c) for c in params["choices"])
    return str(action.help % params)


def _invocation(action: argparse.Action) -> str:
    if not action.option_strings:
        return str(action.metavar or action.dest)
    if action.nargs == 0:
        return ", ".join(action.option_strings)
    if action.metavar is not None:
        metavar = str(action.metavar)
    elif action.choices is not None:
        metavar = "{" + ",".join(str(c) for c in action.choices) + "}"
    else:
        metavar = action.dest.upper()
    return ", ".join(f"{o} {metavar}" for o in action.option_strings)


def _usage(parser: argparse.ArgumentParser) -> list[str]:
    usage = argparse.HelpFormatter(parser.prog, width=90)
    usage.add_usage(parser.usage, parser._actions, parser._mutually_exclusive_groups)
    return ["::", "", *("   " + line for line in usage.format_help().strip().splitlines()), ""]


def _options(parser: argparse.ArgumentParser, underline: str) -> list[str]:
    lines: list[str] = []
    for group in parser._action_groups:
        actions = [a for a in group._group_actions if a.help is not argparse.SUPPRESS and not isinstance(a, argparse._SubParsersAction)]
        if not actions:
            continue
        title = _sentence(group.title or "options")
        lines += [title, underline * len(title), ""]
        for action in actions:
            lines += [f"``{_invocation(action)}``", f"   {_escape(_help(action, parser.prog)) or '(no help)'}", ""]
    return lines


def cli_reference(parser: argparse.ArgumentParser) -> list[str]:
    """The reST of the command-line reference of ``parser`` and its subcommands."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {c.dest: c.help for c in sub._choices_actions}
    lines = [_escape(parser.description or ""), "", *_usage(parser), *_options(parser, "-")]
    for name, subparser in sub.choices.items():
        title = f"``{parser.prog} {name}``"
        lines += [f".. _cli-{name}:", "", title, "-" * len(title), "", _sentence(_escape(str(helps.get(name) or ""))), ""]
        lines += [*_usage(subparser), *_options(subparser, "~")]
    return lines


class CliDirective(SphinxDirective):
    """``.. tripedal-cli::``: every subcommand of ``tripedal`` with its usage and options."""

    def run(self) -> list[nodes.Node]:
        from tripedal.cli import build_parser

        return _parse(self, cli_reference(build_parser()))


def setup(app: Sphinx) -> dict[str, Any]:
    app.add_directive("tripedal-module", ModuleDirective)
    app.add_directive("tripedal-cli", CliDirective)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
