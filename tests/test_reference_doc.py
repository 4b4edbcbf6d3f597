"""docs/reference.md against asymq/conf/: the YAML is the truth, the page copies its defaults.

The page's tables are read as they are written. A key cell holds backticked keys (`.b` after
`a.b` is a sibling of `a.b`); a row of several keys takes as many comma-separated values. A
value cell's value is its first token: a number (3e-4, 1e6, 1,000,000 and 1M are numbers), true
or false, null, a [list], `code` or a word; what follows is commentary, except a trailing
"(name, ...)" that says which of the column's files (or env families) the value is for, as in
"1 (ddpg), 2 (td3)". An interpolation ${a.b} is written `a.b`; ${oc.select:a.b,c} as `a.b` ...
else c; ${families.${env.family}.KEY} is compared family by family. "—" is no value.

Each check returns the disagreements, each naming the file, the key, the YAML's value and the
page's: a value that differs, a row whose key the YAML lacks, and (for tables that document whole
files or groups: run settings, algorithms, losses, launchers, env files, paper temperatures,
presets) a key or file without a row. Plain YAML through OmegaConf: no torch, no composition.
"""

from __future__ import annotations

import ast
import copy
import functools
import itertools
import math
import re
from pathlib import Path

import pytest
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "asymq" / "conf"
PAGE = ROOT / "docs" / "reference.md"

NUMBER = r"[-−+]?(?:\d{1,3}(?:,\d{3})+|\d+)(?:\.\d+)?(?:e[-−+]?\d+)?[kM]?(?!\w)"
NOT_DOCUMENTED = {"_target_", "name"}  # a file's class (checked against headings) and its own name


class Absent:
    """The page's "—": no value."""

    def __repr__(self) -> str:
        return "—"


ABSENT = Absent()
# Interpolations the page describes in words.
DESCRIBED = {"${asymq_dirname:${hydra.job.override_dirname}}": "the overrides"}


# ------------------------------------------------------------------------------- the YAML


def options(group: str) -> list[str]:
    """A group's choices: its files, without the bases (``_*.yaml``)."""
    return sorted(p.stem for p in (CONF / group).glob("*.yaml") if not p.stem.startswith("_"))


@functools.cache
def _read(path: Path) -> dict:
    return OmegaConf.to_container(OmegaConf.load(path), resolve=False)


def raw(group: str, name: str) -> dict:
    """``conf/<group>/<name>.yaml`` as written (interpolations unresolved)."""
    return copy.deepcopy(_read(CONF / group / f"{name}.yaml" if group else CONF / f"{name}.yaml"))


def merge(base: dict, over: dict) -> dict:
    """``over`` on ``base`` as Hydra merges a defaults list: dicts key by key, anything else replaced."""
    out = dict(base)
    for k, v in over.items():
        out[k] = merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def load(group: str, name: str) -> dict:
    """``conf/<group>/<name>.yaml`` merged over the bases its defaults list names (unresolved)."""
    own = raw(group, name)
    merged = {}
    for base in own.pop("defaults", []):
        if isinstance(base, str) and base != "_self_":
            merged = merge(merged, load(group, base))
    return merge(merged, own)


def leaves(d: dict, prefix: str = "") -> list[str]:
    out = []
    for k, v in d.items():
        if isinstance(v, dict) and v:
            out += leaves(v, f"{prefix}{k}.")
        else:
            out.append(f"{prefix}{k}")
    return out


def get(d: dict, dotted: str):
    for part in dotted.split("."):
        if not isinstance(d, dict) or part not in d:
            raise KeyError(dotted)
        d = d[part]
    return d


def per_family(value) -> str | None:
    """KEY for a value ``${families.${env.family}.KEY}`` (or ``${.families...}``), else None."""
    m = re.fullmatch(r"\$\{\.?families\.\$\{env\.family\}\.(\w+)\}", value) if isinstance(value, str) else None
    return m and m.group(1)


# ------------------------------------------------------------------------------- the page


def sections(text: str) -> dict[str, str]:
    """{heading: its text up to the next heading}, in page order."""
    out, title, lines = {}, "", []
    for line in text.splitlines():
        m = re.match(r"#+ (.*)", line)
        if m:
            out[title] = "\n".join(lines)
            title, lines = m.group(1).strip(), []
        else:
            lines.append(line)
    out[title] = "\n".join(lines)
    return out


def between(secs: dict[str, str], first: str, stop: str) -> dict[str, str]:
    """The sections from ``first`` up to (not including) ``stop``."""
    titles = list(secs)
    return {t: secs[t] for t in titles[titles.index(first) : titles.index(stop)]}


def tables(body: str) -> list[tuple[list[str], list[list[str]]]]:
    """(header cells, rows of cells) of each table in ``body``."""
    out, current = [], []
    for line in [*body.splitlines(), ""]:
        if line.startswith("|"):
            current.append([c.strip() for c in line.strip().strip("|").split("|")])
        elif current:
            out.append((current[0], current[2:]))
            current = []
    return out


def split(text: str, seps: tuple[str, ...] = (", ",)) -> list[str]:
    """``text`` cut at ``seps`` outside brackets, parentheses, braces and backticks."""
    parts, depth, code, start, i = [], 0, False, 0, 0
    while i < len(text):
        ch = text[i]
        if ch == "`":
            code = not code
        elif not code and ch in "([{":
            depth += 1
        elif not code and ch in ")]}":
            depth -= 1
        elif not code and depth == 0:
            sep = next((s for s in seps if text.startswith(s, i)), None)
            if sep:
                parts.append(text[start:i])
                i += len(sep)
                start = i
                continue
        i += 1
    parts.append(text[start:])
    return [p.strip() for p in parts if p.strip()]


def number(token: str) -> float:
    token = token.replace(",", "").replace("−", "-")
    scale = {"k": 1e3, "M": 1e6}.get(token[-1], 1)
    return float(token.rstrip("kM")) * scale


def literal(text: str):
    if re.fullmatch(NUMBER, text):
        return number(text)
    return {"true": True, "false": False, "null": None, "none": None, "—": ABSENT}.get(text.lower(), text.lower())


def lead(part: str) -> tuple[object, str]:
    """(value, commentary) of one value, e.g. "5,000 (replay start)" -> (5000.0, "(replay start)")."""
    part = part.strip()
    if part.startswith("`"):
        end = part.index("`", 1)
        return literal(part[1:end]), part[end + 1 :]
    if part.startswith("["):
        depths = itertools.accumulate({"[": 1, "]": -1}.get(ch, 0) for ch in part)
        end = next(i for i, depth in enumerate(depths) if depth == 0)
        return tuple(lead(p)[0] for p in split(part[1:end])), part[end + 1 :]
    m = re.match(NUMBER, part) or re.match(r"[^\s,;:()]+", part)
    return literal(m.group()), part[m.end() :]


def normal(value):
    """A YAML value in the page's terms."""
    if isinstance(value, bool) or value is None:
        return value
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, (list, tuple)):
        return tuple(normal(v) for v in value)
    if isinstance(value, dict):
        return ABSENT  # a group: its row says "—", its keys have rows of their own
    m = re.fullmatch(r"\$\{([\w.]+)\}", value)
    if m:
        return m.group(1).lower()
    value = value.replace("${now:%Y-%m-%d}", "<date>").replace("${now:%H-%M-%S}", "<time>")
    return re.sub(r"\$\{(\w+)(?:\.name)?\}", r"<\1>", value).lower()


def equal(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-9)
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(equal(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and a == b


def agrees(yaml_value, part: str) -> bool:
    if isinstance(yaml_value, str) and yaml_value in DESCRIBED:
        return part.lower().startswith(DESCRIBED[yaml_value])
    doc, rest = lead(part)
    m = re.fullmatch(r"\$\{oc\.select:([\w.]+),(\w+)\}", yaml_value) if isinstance(yaml_value, str) else None
    if m:
        return doc == m.group(1).lower() and re.search(rf"\belse {m.group(2)}\b", rest) is not None
    return equal(normal(yaml_value), doc)


def keys_of(cell: str) -> list[str]:
    """The keys a key cell names; `.b` after `a.b` is `a.b`'s sibling."""
    out = []
    for name in re.findall(r"`([^`]+)`", cell):
        if name.startswith(".") and out:
            name = out[-1].rsplit(".", 1)[0] + name
        out.append(name)
    return out


def tag(part: str, aliases: dict[str, str]) -> tuple[str, list[str]] | None:
    """(value, the files it is for) when ``part`` ends in "(name, ...)" naming only ``aliases``."""
    m = re.fullmatch(r"(.*?)\s*\(([^()]*)\)", part)
    if not m:
        return None
    names = [n.strip().lower() for n in m.group(2).split(",")]
    if not all(n in aliases for n in names):
        return None
    return m.group(1), [aliases[n] for n in names]


def values(cell: str, keys: list[str], aliases: dict[str, str]) -> dict[str, dict[str, str]]:
    """{key: {file or "*" (all the column's files): the value's text}} of one value cell."""
    parts = split(cell)
    if len(keys) > 1:
        if len(parts) != len(keys):
            return {k: {"*": f"{len(parts)} values for {len(keys)} keys: {cell}"} for k in keys}
        return {k: {"*": p} for k, p in zip(keys, parts)}
    tagged = [tag(p, aliases) for p in parts]
    if keys and len(parts) > 1 and all(tagged):
        return {keys[0]: {name: value for value, names in tagged for name in names}}
    return {k: {"*": cell} for k in keys}


class Errors(list):
    def value(self, file: str, key: str, yaml_value, part: str | None, where: str) -> None:
        if part is None:
            self.append(f"{file}: `{key}` = {yaml_value!r}, but {where} gives it no value")
        elif not agrees(yaml_value, part):
            self.append(f"{file}: `{key}` = {yaml_value!r} in the YAML, but {where} says {part!r}")

    def unknown(self, file: str, key: str, where: str) -> None:
        self.append(f"{where} has a row for `{key}`, which {file} does not have")

    def missing(self, file: str, keys, where: str) -> None:
        for key in sorted(keys):
            self.append(f"{file}: `{key}` has no row in {where}")


def aliases_of(names) -> dict[str, str]:
    return {n.lower(): n for n in names}


# ------------------------------------------------------------------------------- the checks


def check_run_settings(secs: dict[str, str]) -> Errors:
    errors, cfg = Errors(), raw("", "config")
    file, families = "conf/config.yaml", cfg["families"]
    documented = set()
    for title in ("Run settings", "Estimation bias"):
        where = f"the page's {title!r} table"
        for header, rows in tables(secs[title]):
            assert header[:2] == ["key", "default"], header
            for row in rows:
                keys = keys_of(row[0])
                for key, parts in values(row[1], keys, aliases_of(families)).items():
                    try:
                        yaml_value = get(cfg, key)
                    except KeyError:
                        errors.unknown(file, key, where)
                        continue
                    documented.add(key)
                    inner = per_family(yaml_value)
                    if inner is None:
                        errors.value(file, key, yaml_value, parts.get("*"), where)
                        continue
                    for fam in families:
                        errors.value(
                            file,
                            f"families.{fam}.{inner}",
                            families[fam][inner],
                            parts.get(fam, parts.get("*")),
                            f"{where} (`{key}`, {fam})",
                        )
                        documented.add(f"families.{fam}.{inner}")
                if "hydra.sweep.dir" in keys:  # the keys a job's directory name leaves out
                    said = re.search(r"\(not ([^()]*)\)", row[2])
                    said = set(re.findall(r"`([^`]+)`", said.group(1))) if said else set()
                    yaml_value = set(cfg["hydra"]["job"]["config"]["override_dirname"]["exclude_keys"])
                    if said != yaml_value:
                        errors.append(
                            f"{file}: override_dirname.exclude_keys = {sorted(yaml_value)}, but the "
                            f"`hydra.sweep.dir` row names {sorted(said)}"
                        )
    # hydra's own node is documented only for the directories above
    errors.missing(
        file,
        {k for k in leaves(cfg) if k.split(".")[0] not in ("defaults", "hydra")} - documented,
        "the page's 'Run settings' or 'Estimation bias' table",
    )
    # the defaults list, as the paragraph above the table states it
    intro = secs["Run settings"].split("\n|")[0]
    said = dict(re.findall(r"`(\w+): (\w+)`", intro))
    for entry in cfg["defaults"]:
        if not isinstance(entry, dict):
            continue
        ((group, choice),) = entry.items()
        if group.startswith("override "):
            continue
        if group.startswith("optional "):
            template = f"{group.split()[1]}/{normal(choice)}"
            if f"`{template}`" not in intro:
                errors.append(
                    f"{file}: the defaults list has `{group}: {choice}`, but 'Run settings' does not name `{template}`"
                )
            continue
        if group not in said:
            errors.append(f"{file}: the defaults list picks `{group}: {choice}`, which 'Run settings' does not name")
        elif not agrees(choice, page_choice := said.pop(group)):
            errors.append(
                f"{file}: the defaults list picks `{group}: {choice}`, but 'Run settings' says `{group}: {page_choice}`"
            )
    for group in said:
        errors.append(f"'Run settings' names `{group}: {said[group]}`, which {file}'s defaults list does not have")
    return errors


def check_algorithms(secs: dict[str, str]) -> Errors:
    errors = Errors()
    algos = {name: load("algo", name) for name in options("algo")}
    documented = {name: set() for name in algos}
    for title, body in between(secs, "Algorithms", "Losses").items():
        cls = re.search(r"\(`(\w+)`\)", title)
        for header, rows in tables(body):
            where = f"the page's {title!r} table"
            if header[0] != "key":
                continue
            if header[-1] == "source":  # columns of algo files
                columns = [re.split(r",\s*|\s*/\s*", col) for col in header[1:-1]]
                for name in (n for names in columns for n in names):
                    if name not in algos:
                        errors.append(f"{where} has a column for `{name}`, which conf/algo/ does not have")
                    elif cls and not str(algos[name].get("_target_", "")).endswith("." + cls.group(1)):
                        errors.append(
                            f"conf/algo/{name}.yaml: `_target_` = {algos[name].get('_target_')!r}, "
                            f"but the page files it under {title!r}"
                        )
                for row in rows:
                    keys = keys_of(row[0])
                    for names, cell in zip(columns, row[1:-1]):
                        for key, parts in values(cell, keys, aliases_of(names)).items():
                            for name in (n for n in names if n in algos):
                                file = f"conf/algo/{name}.yaml (with its bases)"
                                if key not in algos[name]:
                                    errors.unknown(file, key, where)
                                    continue
                                documented[name].add(key)
                                errors.value(
                                    file,
                                    key,
                                    algos[name][key],
                                    parts.get(name, parts.get("*")),
                                    f"{where}, column {names}",
                                )
            else:  # columns of env families: DQN's `families:` table
                fams = [h.split()[0] for h in header[1:]]
                for name in (n for n in algos if "families" in algos[n]):
                    file = f"conf/algo/{name}.yaml (with its bases)"
                    for row in rows:
                        keys = keys_of(row[0])
                        for fam, cell in zip(fams, row[1:]):
                            for key, parts in values(cell, keys, {}).items():
                                if key not in algos[name] or fam not in algos[name]["families"]:
                                    errors.unknown(file, key if key in algos[name] else f"families.{fam}", where)
                                    continue
                                inner = per_family(algos[name][key])
                                if inner is None:
                                    errors.append(
                                        f"{file}: `{key}` = {algos[name][key]!r} is not per family, but "
                                        f"{where} lists it per family"
                                    )
                                    continue
                                documented[name] |= {key, f"families.{fam}.{inner}"}
                                errors.value(
                                    file,
                                    f"families.{fam}.{inner}",
                                    algos[name]["families"][fam][inner],
                                    parts["*"],
                                    f"{where}, column {fam}",
                                )
    for name, cfg in algos.items():
        errors.missing(
            f"conf/algo/{name}.yaml (with its bases)",
            set(leaves(cfg)) - NOT_DOCUMENTED - documented[name],
            "the page's 'Algorithms' tables",
        )
    # "`td3` builds on `ddpg`; `sac_d` and `redq` on `sac_s`; ..."
    intro = secs["Algorithms"].split("\n\n")[0]
    said = {}
    for clause in re.findall(r"(`\w+`(?:,? (?:and )?`\w+`)* (?:builds )?on `\w+`)", intro):
        *children, parent = re.findall(r"`(\w+)`", clause)
        said |= dict.fromkeys(children, parent)
    for name in algos:
        bases = [b for b in raw("algo", name).get("defaults", []) if isinstance(b, str) and not b.startswith("_")]
        parent = bases[0] if bases else None
        if said.get(name) != parent:
            errors.append(f"conf/algo/{name}.yaml builds on {parent!r}, but 'Algorithms' says {said.get(name)!r}")
    return errors


def check_losses(secs: dict[str, str]) -> Errors:
    errors, where = Errors(), "the page's 'Losses' table"
    losses = {name: load("loss", name) for name in options("loss")}
    documented = {}
    (header, rows), *_ = tables(secs["Losses"])
    assert header[:3] == ["file", "key", "default"], header
    name = None
    for row in rows:
        name = keys_of(row[0])[0] if row[0] else name
        if name not in losses:
            errors.append(f"{where} has a row for `{name}`, which conf/loss/ does not have")
            continue
        documented.setdefault(name, set())
        for key, parts in values(row[2], keys_of(row[1]), {}).items():
            file = f"conf/loss/{name}.yaml"
            if key not in losses[name]:
                errors.unknown(file, key, where)
                continue
            documented[name].add(key)
            errors.value(file, key, losses[name][key], parts["*"], where)
    for name, cfg in losses.items():
        if name not in documented:
            errors.append(f"conf/loss/{name}.yaml has no row in {where}")
        else:
            errors.missing(f"conf/loss/{name}.yaml", set(leaves(cfg)) - NOT_DOCUMENTED - documented[name], where)
    return errors


def snake(game: str) -> str:
    return re.sub(r"(?<=[a-z])(?=[A-Z])", "_", game).lower()


def method(text: str) -> list[tuple[str, str]]:
    """[(algo, loss)] of names such as "DDPG+SMSE", "SAC-S+SMSE", "DDPG+L̂1"."""
    text = text.encode("ascii", "ignore").decode()
    return [
        (a.lower().replace("-", "_"), loss.lower().replace("\\*", "_star"))
        for a, loss in re.findall(r"([A-Za-z-]+)\+([A-Za-z0-9]+(?:\\\*)?)", text)
    ]


def check_paper_temperatures(secs: dict[str, str]) -> Errors:
    errors, body = Errors(), secs["Paper temperatures"]
    files = {p.stem: raw("paper", p.stem) for p in (CONF / "paper").glob("*.yaml")}
    said = {}  # file stem -> the page's value
    (header, rows), *_ = tables(body)
    columns = [method(h) for h in header[1:]]
    for row in rows:
        for methods, cell in zip(columns, row[1:]):
            for algo, loss in methods:
                said[f"{algo}_{loss}_{row[0].lower()}"] = cell
    methods = method(re.search(r"(\S+), Table \d \(", body).group(1))
    for family, pairs in re.findall(r"Table \d \((\w+)\): ([^.]*)\.", " ".join(body.split())):
        for pair in split(pairs):
            game, cell = pair.split(" ", 1)
            for algo, loss in methods:
                said[f"{algo}_{loss}_{family.lower()}_{snake(game)}"] = cell
    for stem, part in said.items():
        if stem not in files:
            errors.append(
                f"'Paper temperatures' gives a temperature for {stem}, but conf/paper/{stem}.yaml does not exist"
            )
        else:
            errors.value(f"conf/paper/{stem}.yaml", "loss.T", get(files[stem], "loss.T"), part, "'Paper temperatures'")
    for stem, cfg in files.items():
        if stem not in said:
            errors.append(f"conf/paper/{stem}.yaml (loss.T = {get(cfg, 'loss.T')}) is not in 'Paper temperatures'")
        errors.missing(f"conf/paper/{stem}.yaml", set(leaves(cfg)) - {"loss.T"}, "'Paper temperatures'")
    return errors


def key_values(cell: str) -> tuple[str | None, dict[str, list[str]]]:
    """("X" for "as `X`, plus ...", {key: its values}) of a "`key` value, `k1`/`k2` value" cell; a
    value without a key continues the previous key's; "; " ends a key; text after it without a key
    is commentary."""
    inherit, items = None, {}
    for group in split(cell, ("; ",)):
        current = None
        for part in split(group, (", ", " and ")):
            if m := re.fullmatch(r"as `(\w+)`", part):
                inherit = m.group(1)
            elif m := re.match(r"(?:plus )?((?:`[\w.]+`/?)+):?\s*(.*)", part):
                current = re.findall(r"`([\w.]+)`", m.group(1))
                items |= {k: [m.group(2)] for k in current}
            elif current:
                for k in current:
                    items[k].append(part)
    return inherit, items


def check_launchers(secs: dict[str, str]) -> Errors:
    errors, where = Errors(), "the page's 'Launchers' table"
    launchers = {name: load("launcher", name).get("hydra", {}).get("launcher", {}) for name in options("launcher")}
    (header, rows), *_ = tables(secs["Launchers"])
    assert header[0] == "file" and "defaults" in header, header
    said = {}
    for row in rows:
        name = keys_of(row[0])[0]
        inherit, items = key_values(row[header.index("defaults")])
        said[name] = {**said.get(inherit, {}), **items}
    for name, cfg in launchers.items():
        file = f"conf/launcher/{name}.yaml (with its bases): hydra.launcher"
        if name not in said:
            errors.append(f"conf/launcher/{name}.yaml has no row in {where}")
            continue
        for key, parts in said[name].items():
            if key not in cfg:
                errors.unknown(file, key, where)
            else:
                errors.value(file, key, cfg[key], ", ".join(parts), where)
        errors.missing(file, set(cfg) - set(said[name]), where)
    errors += [f"{where} has a row for `{n}`, which conf/launcher/ does not have" for n in said if n not in launchers]
    return errors


def env_files(cell: str) -> tuple[str, dict[str, str]]:
    """(prefix, {name as the page may say it: env file}) of "hopper, ant" or "minatar_{asterix, ...}"."""
    m = re.fullmatch(r"(\w*)\{(.*)\}", cell)
    prefix, names = (m.group(1), split(m.group(2))) if m else ("", split(cell))
    return prefix, {**{n: prefix + n for n in names}, **{prefix + n: prefix + n for n in names}}


def check_environments(secs: dict[str, str]) -> Errors:
    errors, body = Errors(), secs["Environments"]
    where = "the page's 'Environments' table"
    envs = {name: load("env", name) for name in options("env")}
    intro = re.sub(r"\([^()]*\)", "", body.split("\n|")[0])
    required = re.findall(r"`(\w+)`", re.search(r"Every file has (.*?); optional keys", intro, re.DOTALL).group(1))
    optional = re.findall(r"`(\w+)`", re.search(r"optional keys are (.*?),\s+listed in", intro, re.DOTALL).group(1))
    code = ast.parse((ROOT / "asymq" / "envs.py").read_text())
    in_code = next(
        ast.literal_eval(n.value)
        for n in code.body
        if isinstance(n, ast.Assign) and any(getattr(t, "id", None) == "OPTIONAL_KEYS" for t in n.targets)
    )
    if set(optional) != set(in_code):
        errors.append(f"asymq.envs.OPTIONAL_KEYS = {list(in_code)}, but 'Environments' lists {optional}")
    seen = set()
    (header, rows), *_ = tables(body)
    for row in rows:
        prefix, names = env_files(row[0])
        for name in sorted(set(names.values())):
            file = f"conf/env/{name}.yaml (with its bases)"
            if name not in envs:
                errors.append(f"{where} has a row for {name}, which conf/env/ does not have")
                continue
            cfg, seen = envs[name], seen | {name}
            documented = {"name"}
            if cfg.get("name") != name:
                errors.append(f"{file}: `name` = {cfg.get('name')!r}, not the file's name")
            for col, cell in zip(header[1:], row[1:]):
                if col == "`id`":
                    documented |= {"id", "version"}
                    actual = str(cfg["id"]).replace("${.version}", str(cfg["version"]))
                    pieces = re.split(r"<\w+>", lead(cell)[0] if cell.startswith("`") else cell)
                    m = re.fullmatch("([A-Za-z0-9]+)".join(map(re.escape, pieces)), actual, re.IGNORECASE)
                    if not m or any(g.lower() != name.removeprefix(prefix).replace("_", "") for g in m.groups()):
                        errors.append(f"{file}: `id` = {actual!r}, but {where} says {cell!r}")
                elif col == "other keys":
                    _, items = key_values(cell)
                    for key, parts in items.items():
                        tagged = [tag(p, names) for p in parts]
                        if len(parts) == 1 and not tagged[0]:
                            part = parts[0]
                        elif all(tagged):
                            part = next((v for v, files in tagged if name in files), None)
                        else:
                            errors.append(
                                f"{where}: `{key}` in the {row[0]} row: {', '.join(parts)} (one value, or "
                                f"one per named file)"
                            )
                            continue
                        if key not in optional:
                            errors.append(f"{where}: `{key}` in 'other keys' is not one of the optional keys")
                        if part is None:
                            if cfg.get(key) is not None:
                                errors.value(file, key, cfg[key], None, where)
                        elif key not in cfg:
                            errors.unknown(file, key, where)
                        else:
                            errors.value(file, key, cfg[key], part, where)
                        documented.add(key)
                elif keys := keys_of(col):
                    for key, parts in values(cell, keys, {}).items():
                        if key not in cfg:
                            errors.unknown(file, key, where)
                        else:
                            documented.add(key)
                            errors.value(file, key, cfg[key], parts["*"], f"{where}, column {col}")
            undocumented = {k for k in set(cfg) - documented if cfg[k] is not None or k not in optional}
            errors.missing(file, undocumented, where)
            errors.missing(file, set(required) - set(cfg), "the file (the page says every env file has it)")
            for key in set(cfg) - set(required) - set(optional):
                errors.append(f"{file}: `{key}` is neither a key every env file has nor an optional key on the page")
    errors += [f"conf/env/{name}.yaml has no row in {where}" for name in envs if name not in seen]
    return errors


def check_presets(secs: dict[str, str]) -> Errors:
    errors = Errors()
    for title, group in (("Sweep presets", "sweep"), ("Campaign stages", "campaign")):
        (_header, rows), *_ = tables(secs[title])
        said = {name for row in rows for name in keys_of(row[0])}
        for name in sorted(said - set(options(group))):
            errors.append(f"'{title}' has a row for `{name}`, which conf/{group}/ does not have")
        for name in sorted(set(options(group)) - said):
            errors.append(f"conf/{group}/{name}.yaml has no row in '{title}'")
    # "Every stage shares `_base.yaml`: the union sweeper, `launcher: packed`, ..."
    base = raw("campaign", "_base")
    chosen = {k.split("/")[-1]: v for d in base.get("defaults", []) if isinstance(d, dict) for k, v in d.items()}
    shared = re.search(r"`_base\.yaml`:([^(]*)", secs["Campaign stages"]).group(1)
    for key, value in re.findall(r"`(\w+): ([^`]+)`", shared):
        yaml_value = base.get(key, chosen.get(key, ABSENT))
        if yaml_value is ABSENT:
            errors.unknown("conf/campaign/_base.yaml", key, "'Campaign stages'")
        else:
            errors.value("conf/campaign/_base.yaml", key, yaml_value, value, "'Campaign stages'")
    return errors


CHECKS = [
    check_run_settings,
    check_algorithms,
    check_losses,
    check_paper_temperatures,
    check_launchers,
    check_environments,
    check_presets,
]


@pytest.fixture(scope="module")
def page() -> dict[str, str]:
    return sections(PAGE.read_text())


@pytest.mark.parametrize("check", CHECKS, ids=lambda c: c.__name__.removeprefix("check_"))
def test_reference_matches_conf(check, page):
    errors = check(page)
    if errors:
        pytest.fail(
            "docs/reference.md disagrees with asymq/conf/ (the YAML is the truth):\n" + "\n".join(errors), pytrace=False
        )


@pytest.mark.parametrize(
    "old, new, check, expect",
    [
        ("| `bias.pairs` | 10000 |", "| `bias.pairs` | 1e5 |", check_run_settings, "`bias.pairs` = 10000"),
        ("| `bias.envs` |", "| `bias.envz` |", check_run_settings, "`bias.envz`, which"),
        ("| `log_every` | 1000 |", "| `log_everyone` | 1000 |", check_run_settings, "`log_every` has no row"),
        (
            "| `noise_clip` | 0.0 | 0.5 |",
            "| `noise_clip` | 0.0 | 0.05 |",
            check_algorithms,
            "td3.yaml (with its bases): `noise_clip`",
        ),
        ("| `n_step` | 1 | 3 | 1 |", "| `n_step` | 1 | 1 | 1 |", check_algorithms, "`families.atari.n_step` = 3"),
        (
            "| `ebr_low`, `ebr_high` | 0.95, 0.98 |",
            "| `ebr_low`, `ebr_high` | 0.95, 0.97 |",
            check_losses,
            "`ebr_high`",
        ),
        ("Riverraid 100,", "Riverraid 10,", check_paper_temperatures, "dqn_smse_atari_riverraid"),
        ("`mem_gb` 4", "`mem_gb` 8", check_launchers, "`mem_gb` = 4"),
        ("`eval_epsilon` 0.005", "`eval_epsilon` 0.05", check_environments, "atari_breakout.yaml"),
    ],
)
def test_a_wrong_page_fails(old, new, check, expect):
    """The checks see a wrong value, a key the YAML lacks and a key without a row."""
    text = PAGE.read_text()
    assert old in text, f"the page no longer has {old!r}: update this test's example"
    errors = check(sections(text.replace(old, new, 1)))
    assert any(expect in e for e in errors), errors


@pytest.mark.parametrize(
    "yaml_value, page",
    [
        (1000000, "1e6"),
        (1000000, "1,000,000"),
        (1000000, "1M"),
        (100000, "100k frames"),
        (3.0e-4, "3e-4"),
        (-1, "−1 (hopper)"),
        (True, "True"),
        (True, "true"),
        (None, "None"),
        (None, "null"),
        ([256, 256], "[256, 256]"),
        ([], "[]"),
        ("rmsprop", "RMSprop (centered)"),
        ("${env.total_steps}", "`env.total_steps`"),
        ("${oc.select:env.mbpo_target_entropy,auto}", "`env.mbpo_target_entropy` where set, else auto"),
        ("outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${algo.name}_s${seed}", "`outputs/<date>/<time>_<algo>_s<seed>`"),
    ],
)
def test_values_compare_as_written(yaml_value, page):
    assert agrees(yaml_value, page)


@pytest.mark.parametrize(
    "yaml_value, page",
    [
        (1000000, "1e5"),
        (1, "True"),
        (0, "null"),
        (None, "—"),
        ([256, 256], "[256]"),
        ("${env.total_steps}", "1000000"),
        ("${oc.select:env.mbpo_target_entropy,auto}", "`env.mbpo_target_entropy`, else -1"),
        ({"a": 1}, "1"),
    ],
)
def test_different_values_differ(yaml_value, page):
    assert not agrees(yaml_value, page)
