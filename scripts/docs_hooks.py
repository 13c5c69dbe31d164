"""mkdocs hooks of the documentation site (``mkdocs.yml``: ``hooks``): reference tables generated
from the code at build time, so the pages cannot drift from it.

A page asks for a table with a directive on a line of its own:

``{{ settings: dotted.path.Model }}``
    a pydantic model's fields: name, type, default, bounds, description (a pydantic-settings
    model's fields by their environment variables, ``PATHCHASE_QUEUE_URL``). A field list after a
    ``|`` keeps those fields, in that order: ``{{ settings: planner_core.documents.PlannerSettings | w1, w2 }}``.
``{{ cli }}``
    every ``pathchase`` command: usage, help, arguments and options (from the typer app).
``{{ openapi }}``
    the REST API: every operation of ``service.app.create_app().openapi()``, its parameters,
    body and answers, then the schemas it names.
``{{ limits }}``
    the scenario size limits (``planner_core.documents.LIMITS``).
``{{ scenarios }}``
    the built-in scenarios and what each is.

The OpenAPI document itself is added to the site as ``openapi.json``. An unknown directive, a
model or field that does not exist, fails the build.
"""

from __future__ import annotations

import importlib
import json
import re
import types
import typing
from typing import Any

from mkdocs.config.defaults import MkDocsConfig
from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File, Files
from mkdocs.structure.pages import Page

DIRECTIVE = re.compile(r"^\{\{\s*([a-z]+)\s*(?::\s*([^}|]+?)\s*(?:\|\s*([^}]*?)\s*)?)?\}\}[ \t]*$", re.M)


# ---------------------------------------------------------------------------------- helpers
def _cell(text: object) -> str:
    """One Markdown table cell: no newline, no bare pipe outside code spans (the table
    extension leaves pipes inside code spans alone, and would show an escaped one as is)."""
    pieces = " ".join(str(text).split()).split("`")
    return "`".join(p if i % 2 else p.replace("|", "\\|") for i, p in enumerate(pieces))


def _prose(text: object) -> str:
    """Description text for a cell: brackets outside code spans escaped, so that ``[j][k]`` is
    not read as a reference link."""
    pieces = str(text).split("`")
    return "`".join(p if i % 2 else p.replace("[", "\\[").replace("]", "\\]") for i, p in enumerate(pieces))


def _code(text: object) -> str:
    return f"`{text}`" if str(text) != "" else ""


def _table(head: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
    out += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def _import(dotted: str) -> Any:
    module, _, name = dotted.rpartition(".")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise PluginError(f"docs: cannot import {dotted!r}: {exc}") from exc


# --------------------------------------------------------------------------------- settings
def _num(v: Any) -> str:
    return str(v) if isinstance(v, int) else f"{v:g}"


def _bounds(metadata: list[Any]) -> str:
    lo = hi = None
    lo_open = hi_open = False
    for m in metadata:
        for attr, is_lo, is_open in (("ge", True, False), ("gt", True, True), ("le", False, False), ("lt", False, True)):
            v = getattr(m, attr, None)
            if v is None:
                continue
            if is_lo:
                lo, lo_open = v, is_open
            else:
                hi, hi_open = v, is_open
    if lo is None and hi is None:
        return ""
    if hi is None:
        return f"{'>' if lo_open else '≥'} {_num(lo)}"
    if lo is None:
        return f"{'<' if hi_open else '≤'} {_num(hi)}"
    return f"{'(' if lo_open else '['}{_num(lo)}, {_num(hi)}{')' if hi_open else ']'}"


def _type_text(annotation: Any) -> str:
    """A readable type: ``float``, ``[float, float]``, ``list of PolygonShape``, ``int | null``, ``"a" | "b"``."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is typing.Literal:
        return " | ".join(json.dumps(a) for a in args)
    if origin is typing.Annotated:
        return _type_text(args[0])
    if origin in (typing.Union, types.UnionType):
        return " | ".join("null" if a is type(None) else _type_text(a) for a in args)
    if origin in (tuple, list):
        if origin is tuple and args and args[-1] is not Ellipsis:
            return "[" + ", ".join(_type_text(a) for a in args) + "]"
        return f"list of {_type_text(args[0])}" if args else "list"
    if origin is dict:
        return "object"
    name = getattr(annotation, "__name__", None)
    return name if name else str(annotation).replace("typing.", "")


def _type_name(annotation: Any) -> str:
    return f"`{_type_text(annotation)}`"


def _default(value: Any) -> str:
    if hasattr(value, "model_dump"):
        return "all defaults"
    return f"`{json.dumps(value, default=str)}`"


def settings_table(model_path: str, fields: list[str] | None = None) -> str:
    """The fields of the pydantic model at ``model_path`` (all, or ``fields`` in that order)."""
    model = _import(model_path)
    known = getattr(model, "model_fields", None)
    if not isinstance(known, dict):
        raise PluginError(f"docs: {model_path} is not a pydantic model")
    # a pydantic-settings model is configured by environment variables: show their names
    prefix = str(getattr(model, "model_config", {}).get("env_prefix", "") or "")
    names = fields if fields else list(known)
    missing = [n for n in names if n not in known]
    if missing:
        raise PluginError(f"docs: {model_path} has no field {', '.join(missing)}")
    rows = []
    for name in names:
        f = known[name]
        default = "required" if f.is_required() else _default(f.get_default(call_default_factory=True))
        shown = prefix + name.upper() if prefix else f.alias or name
        rows.append([f"`{shown}`", _type_name(f.annotation), default, _bounds(list(f.metadata)), _prose(f.description or "")])
    return _table(["field", "type", "default", "bounds", "description"], rows)


# ---------------------------------------------------------------------------------------- cli
def _rst_to_md(text: str) -> str:
    """Docstring markup of the command help (``code``) as Markdown (`code`)."""
    return text.replace("``", "`")


def _param_kind(p: Any, ctx: Any) -> str:
    if getattr(p, "is_flag", False):
        return "flag"
    try:
        shown = p.display_type(ctx)
    except TypeError:
        shown = p.display_type()
    except AttributeError:
        shown = getattr(getattr(p, "type", None), "name", "")
    return f"`{str(shown).strip()}`" if str(shown).strip() else ""


def cli_reference() -> str:
    """Every command of the typer app: typer builds its own click command tree, so this walks
    that tree with the contexts its commands make (``context_class``)."""
    import typer.main

    from clients.cli import app

    group: Any = typer.main.get_command(app)
    ctx = group.context_class(group, info_name="pathchase")
    parts = [f"```text\n{group.get_usage(ctx)}\n```", (group.help or "").strip()]
    for name, cmd in group.commands.items():
        sub = cmd.context_class(cmd, info_name=name, parent=ctx)
        parts.append(f"## `pathchase {name}`")
        parts.append(f"```text\n{cmd.get_usage(sub)}\n```")
        parts.append(_rst_to_md((cmd.help or "").strip().replace("\b\n", "")))
        rows = []
        for p in cmd.params:
            if getattr(p, "hidden", False):
                continue
            if p.param_type_name == "argument":
                what = f"`{p.metavar or p.name.upper()}`"
                kind = "argument" + ("" if p.required else ", optional")
            else:
                what = ", ".join(f"`{o}`" for o in [*p.opts, *p.secondary_opts])
                kind = _param_kind(p, sub)
            default = p.default
            shown = "" if default is None or default is False or default in ((), "") or callable(default) else _code(default)
            help_text = _rst_to_md(getattr(p, "help", None) or "")
            env = getattr(p, "envvar", None)
            if env:
                help_text += f" (env `{env}`)"
            rows.append([what, kind, shown, _prose(help_text)])
        if rows:
            parts.append(_table(["argument / option", "kind", "default", "meaning"], rows))
    return "\n\n".join(parts)


# ------------------------------------------------------------------------------------ openapi
def openapi_document() -> dict[str, Any]:
    from service.app import create_app

    doc: dict[str, Any] = create_app().openapi()
    return doc


def _ref_name(schema: dict[str, Any]) -> str:
    if "$ref" in schema:
        name = schema["$ref"].rsplit("/", 1)[1]
        return f"[`{name}`](#schema-{name.lower()})"
    if schema.get("type") == "array" and isinstance(schema.get("items"), dict):
        return f"list of {_ref_name(schema['items'])}"
    for key in ("anyOf", "oneOf"):
        if key in schema:
            return " or ".join(_ref_name(s) for s in schema[key])
    return _code(schema.get("type", "any"))


def openapi_reference() -> str:
    doc = openapi_document()
    parts = [f"OpenAPI {doc.get('openapi', '')}, *{doc['info']['title']}* {doc['info'].get('version', '')}. "
             "The document itself: [openapi.json](openapi.json) (a running service serves the same at `/openapi.json`)."]
    for path, ops in doc["paths"].items():
        for method, op in ops.items():
            parts.append(f"### `{method.upper()} {path}`")
            text = " ".join(s for s in (op.get("summary", ""), op.get("description", "")) if s)
            if text:
                parts.append(text.strip())
            params = op.get("parameters", [])
            if params:
                parts.append(_table(["parameter", "in", "type", "required", "meaning"], [
                    [f"`{p['name']}`", p["in"], _ref_name(p.get("schema", {})), "yes" if p.get("required") else "no",
                     _prose(p.get("description", "") or p.get("schema", {}).get("description", ""))] for p in params]))
            body = op.get("requestBody")
            if body:
                kinds = body.get("content", {})
                shown = ", ".join(f"{_ref_name(v.get('schema', {}))} (`{k}`)" for k, v in kinds.items())
                parts.append(f"Body: {shown}. {body.get('description', '')}".strip())
            rows = []
            for code, ans in op.get("responses", {}).items():
                content = ans.get("content", {})
                shown = ", ".join(f"{_ref_name(v.get('schema', {}))} (`{k}`)" for k, v in content.items()) if content else ""
                rows.append([f"`{code}`", ans.get("description", ""), shown])
            parts.append(_table(["status", "meaning", "body"], rows))
    parts.append("## Schemas")
    for name, schema in doc.get("components", {}).get("schemas", {}).items():
        parts.append(f'### {name} {{ #schema-{name.lower()} }}')
        if schema.get("description"):
            parts.append(_prose(schema["description"].strip()))
        props = schema.get("properties", {})
        if props:
            required = set(schema.get("required", []))
            parts.append(_table(["field", "type", "required", "meaning"], [
                [f"`{k}`", _ref_name(v), "yes" if k in required else "no", _prose(v.get("description", ""))] for k, v in props.items()]))
        elif "enum" in schema:
            parts.append("One of " + ", ".join(f"`{json.dumps(v)}`" for v in schema["enum"]) + ".")
    return "\n\n".join(parts)


# ------------------------------------------------------------------------- limits, scenarios
def limits_table() -> str:
    from dataclasses import asdict

    from planner_core.documents import LIMITS

    return _table(["limit", "value"], [[f"`{k}`", _num(v)] for k, v in asdict(LIMITS).items()])


def scenarios_table() -> str:
    from planner_core import scenarios

    return _table(["name", "what"], [[f"`{n}`", scenarios.describe(n)] for n in scenarios.names()])


# ------------------------------------------------------------------------------------ hooks
def render(name: str, arg: str | None, fields: str | None, where: str) -> str:
    if name == "settings":
        if not arg:
            raise PluginError(f"{where}: {{{{ settings: MODEL }}}} needs a model path")
        return settings_table(arg.strip(), [f.strip() for f in fields.split(",") if f.strip()] if fields else None)
    simple = {"cli": cli_reference, "openapi": openapi_reference, "limits": limits_table, "scenarios": scenarios_table}
    if name not in simple:
        raise PluginError(f"{where}: unknown directive {{{{ {name} }}}} (known: settings, {', '.join(simple)})")
    return simple[name]()


def on_page_markdown(markdown: str, page: Page, config: MkDocsConfig, files: Files) -> str:
    where = page.file.src_uri
    return DIRECTIVE.sub(lambda m: render(m.group(1), m.group(2), m.group(3), where), markdown)


def on_files(files: Files, config: MkDocsConfig) -> Files:
    files.append(File.generated(config, "openapi.json", content=json.dumps(openapi_document(), indent=2)))
    return files
