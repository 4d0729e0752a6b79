"""An env descriptor that travels with artifacts.

An :class:`EnvSpec` is everything that defines a gridworld: the layout (its map
and legend, :meth:`envs.Layout.to_text`, not a path to it), ``slip``, ``slip_forward`` and ``max_steps``, and the
registered id when there is one. Demonstrations and saved policies store
:meth:`EnvSpec.to_dict`, which holds the map itself and its SHA-256, so an
artifact still names its env when it is read from another folder, and two
layouts are the same exactly when their hashes are.
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass
from typing import Any

from envs.layouts import Layout, LayoutError, get_layout, parse_layout
from envs.registration import ENV_IDS, env_kwargs
from envs.tabular import TabularMDP, compile_mdp

DEFAULTS = {"slip": 0.05, "slip_forward": 0.0, "max_steps": 100}


@dataclass(frozen=True)
class EnvSpec:
    """A gridworld: a layout and its dynamics.

    Attributes:
        layout: the parsed map.
        slip: probability that a turn goes the opposite way.
        slip_forward: probability that a forward step goes sideways.
        max_steps: the episode's horizon ``H``.
        env_id: the registered gymnasium id (``SlipperyDistShift1-v0``), or None.
    """

    layout: Layout
    slip: float = DEFAULTS["slip"]
    slip_forward: float = DEFAULTS["slip_forward"]
    max_steps: int = DEFAULTS["max_steps"]
    env_id: str | None = None

    @classmethod
    def resolve(cls, env: str | EnvSpec | Layout, **overrides: Any) -> EnvSpec:
        """An env id, a built-in layout name, a layout file, a map as text, or a spec.

        A name may end in ``?slip=0.1&slip_forward=0.2&max_steps=50`` (any of the three), as
        :attr:`name` writes it; ``overrides`` set the same keywords.
        """
        if isinstance(env, EnvSpec):
            return cls(**{**env.__dict__, **overrides}) if overrides else env
        if isinstance(env, str) and "?" in env and "\n" not in env:
            base, _, query = env.partition("?")
            return cls.resolve(base, **{**parse_dynamics(query, env), **overrides})
        if isinstance(env, str) and env.startswith("generated:"):
            return cls(generated_layout(env), **{**DEFAULTS, **overrides})
        if isinstance(env, str) and env in ENV_IDS:
            kw = env_kwargs(env)
            return cls(get_layout(kw.pop("layout")), **{**kw, **overrides}, env_id=env)
        return cls(get_layout(env), **{**DEFAULTS, **overrides})

    def _dynamics_suffix(self, sep: str = "&") -> str:
        base = self.defaults()
        parts = [
            f"{k}={getattr(self, k)!r}"
            for k in ("slip", "slip_forward", "max_steps")
            if getattr(self, k) != base[k]
        ]
        return sep.join(parts)

    def defaults(self) -> dict:
        """The dynamics of the env id (or the defaults of a layout) before any override."""
        if self.env_id:
            kw = env_kwargs(self.env_id)
            return {k: kw[k] for k in ("slip", "slip_forward", "max_steps")}
        return dict(DEFAULTS)

    @property
    def name(self) -> str:
        """The env id (or the layout's name, a file path for a layout file), with
        ``?slip_forward=0.1`` for dynamics other than its defaults; :meth:`resolve` reads it back."""
        suffix = self._dynamics_suffix()
        return (self.env_id or self.layout.name) + (f"?{suffix}" if suffix else "")

    @property
    def short_name(self) -> str:
        """A name for tables: ``DistShift1`` for ``SlipperyDistShift1-v0``, a file's stem, then
        other dynamics (``DistShift1 slip_forward=0.1``)."""
        if self.env_id:
            base = self.env_id.replace("Slippery", "").replace("-v0", "")
        else:
            base = self.layout.name.rsplit("/", 1)[-1].removesuffix(".txt")
        suffix = self._dynamics_suffix(sep=" ")
        return f"{base} {suffix}" if suffix else base

    @property
    def layout_sha256(self) -> str:
        """SHA-256 of the map (agent and legend included), independent of the layout's name."""
        return hashlib.sha256(self.layout.to_text().encode()).hexdigest()

    @property
    def sha256(self) -> str:
        """SHA-256 of the map and the dynamics."""
        dyn = f"{self.slip!r} {self.slip_forward!r} {self.max_steps}"
        return hashlib.sha256(f"{self.layout.to_text()}\n{dyn}".encode()).hexdigest()

    def kwargs(self) -> dict:
        """Constructor kwargs of :class:`envs.SlipperyGridEnv`."""
        return {
            "layout": self.layout,
            "slip": self.slip,
            "slip_forward": self.slip_forward,
            "max_steps": self.max_steps,
        }

    def mdp(self) -> TabularMDP:
        """The exact model (compiled once per distinct spec in a process)."""
        return _compile(self.layout.to_text(), self.layout.name, self.slip, self.slip_forward, self.max_steps)

    def to_dict(self) -> dict:
        return {
            "env_id": self.env_id,
            "layout_name": self.layout.name,
            "map": self.layout.to_text(),
            "layout_sha256": self.layout_sha256,
            "slip": self.slip,
            "slip_forward": self.slip_forward,
            "max_steps": self.max_steps,
        }

    @classmethod
    def from_dict(cls, d: dict, source: str = "<dict>") -> EnvSpec:
        """Rebuild a spec from :meth:`to_dict`; raises :class:`LayoutError` naming ``source``."""
        try:
            lay = parse_layout(d["map"], name=d.get("layout_name") or "<layout>")
            spec = cls(
                lay,
                float(d["slip"]),
                float(d["slip_forward"]),
                int(d["max_steps"]),
                d.get("env_id"),
            )
        except LayoutError as e:
            raise LayoutError(f"{source}: the stored layout is invalid ({e})") from None
        except (KeyError, TypeError, ValueError) as e:
            raise LayoutError(f"{source}: corrupt env description ({type(e).__name__}: {e})") from None
        if d.get("layout_sha256") not in (None, spec.layout_sha256):
            raise LayoutError(f"{source}: the stored layout does not match its hash")
        return spec


def generated_layout(name: str) -> Layout:
    """``generated:FAMILY:I``: layout ``I`` of the training split of :func:`envs.generate.layout_family`
    ``FAMILY`` (9x7, lava density 0.2, seed 0); ``generated:FAMILY:heldout:I`` (or ``:train:I``)
    names layout ``I`` of that split. A generated layout named by a string."""
    parts = name.split(":")
    split = "train"
    if len(parts) == 4 and parts[2] in ("train", "heldout"):
        split = parts.pop(2)
    if len(parts) != 3 or not parts[2].isdigit() or not parts[1]:
        raise LayoutError(
            f"{name}: a generated layout is named generated:FAMILY:INDEX (the training split) or "
            "generated:FAMILY:heldout:INDEX, e.g. generated:train:0"
        )
    i = int(parts[2])
    lay = _family(parts[1], split, _pow2(i + 1))[i]
    return parse_layout(lay.to_ascii(), name=name)


def _pow2(n: int) -> int:
    return 1 << max(int(n) - 1, 0).bit_length()


@functools.lru_cache(maxsize=32)
def _family(family: str, split: str, n: int):
    """The first ``n`` layouts of a split (the first ``k`` of them are those of ``k``, so a
    cached longer list serves every shorter one: asked for ``I``, the next power of two)."""
    from envs.generate import layout_family

    return tuple(layout_family(family, n, split=split))


def expand_env_names(names: str | list[str]) -> list[str]:
    """Env names with ranges expanded: ``generated:FAMILY:A-B`` (and
    ``generated:FAMILY:heldout:A-B``) is layouts ``A`` to ``B`` inclusive; a comma-separated
    string is split first. Other names are kept as they are (resolve them with :meth:`EnvSpec.resolve`).

    Raises:
        LayoutError: a malformed or empty range.
    """
    items = [x.strip() for x in names.split(",")] if isinstance(names, str) else list(names)
    out: list[str] = []
    for item in filter(None, items):
        head, _, last = item.rpartition(":")
        if item.startswith("generated:") and "-" in last and "?" not in item:
            a, _, b = last.partition("-")
            if not (a.isdigit() and b.isdigit()) or int(b) < int(a):
                raise LayoutError(f"{item}: a range of generated layouts is A-B with A <= B, e.g. 0-99")
            out += [f"{head}:{i}" for i in range(int(a), int(b) + 1)]
        else:
            out.append(item)
    return out


def parse_dynamics(query: str, source: str) -> dict:
    """``slip=0.1&slip_forward=0.2`` as keywords; :class:`LayoutError` naming ``source`` otherwise."""
    out: dict = {}
    for part in filter(None, query.split("&")):
        key, eq, val = part.partition("=")
        if key not in ("slip", "slip_forward", "max_steps") or not eq:
            raise LayoutError(
                f"{source}: after '?' expected slip=, slip_forward= or max_steps=, got {part!r}"
            )
        try:
            out[key] = int(val) if key == "max_steps" else float(val)
        except ValueError:
            raise LayoutError(f"{source}: {key} must be a number, got {val!r}") from None
    if "max_steps" in out and out["max_steps"] < 1:
        raise LayoutError(f"{source}: max_steps must be at least 1, got {out['max_steps']}")
    for k in ("slip", "slip_forward"):
        if k in out and not 0.0 <= out[k] <= 1.0:
            raise LayoutError(f"{source}: {k} must be in [0, 1], got {out[k]}")
    return out


@functools.lru_cache(maxsize=64)
def _compile(text: str, name: str, slip: float, slip_forward: float, max_steps: int) -> TabularMDP:
    return compile_mdp(parse_layout(text, name=name), slip, slip_forward, max_steps)
