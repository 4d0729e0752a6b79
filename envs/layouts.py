"""Gridworld layouts drawn as small ASCII maps, with an optional legend that names the letters.

A layout is a rectangle of characters, one row per line, indexed ``grid[y][x]``
with ``x`` the column (0 at the left) and ``y`` the row (0 at the top), as in
MiniGrid. The characters are:

===========  ==============================================================
``#``        wall (the whole border must be walls)
``.``        empty floor, label ``empty``
``G``        goal, label ``atGoal`` (terminal: reward ``1 - 0.9 t / H``, absorbing)
``L``        lava, label ``lava`` (terminal: reward 0, absorbing)
``> v < ^``  the agent's start cell (empty floor), facing right/down/left/up
``a``-``z``  a floor cell carrying a label: the letter itself, or its name in the legend
`` `` space  empty floor, like ``.``
===========  ==============================================================

Every row must have the same length (spaces count), and the whole border must be walls.

Directions follow MiniGrid: 0 right, 1 down, 2 left, 3 up.

Example, MiniGrid's ``DistShift1``::

    #########
    #>.LLL.G#
    #..LLL..#
    #.......#
    #.......#
    #.......#
    #########

**The legend.** After the map, separated from it by a blank line (or starting right after
it), each line ``X: name [terminal] [colour=C]`` names a letter:

* ``X`` is a letter ``a``-``z`` that appears on the map, or ``G`` or ``L``; ``name`` becomes
  the label of its cells in traces, specifications and ``info["label"]`` (letters, digits,
  ``_`` and ``-``, starting with a letter or ``_``). Every label of a layout is distinct, so a
  name may not repeat another letter's label or ``empty``.
* ``terminal`` (letters only) makes the letter's cells end the episode, like lava: reward 0,
  absorbing, in the exact model and in the MiniGrid env. ``G`` keeps its reward and ``L`` its
  zero; both are always terminal, whatever they are called.
* ``colour=C`` (letters only; ``color=`` also reads) picks the MiniGrid floor colour of its
  cells (red, green, blue, purple, yellow, grey); letters without one cycle through blue,
  purple, yellow and grey in letter order.

Example, the drying-off task's ``LavaComparison`` (:data:`LAVA_COMPARISON`)::

    ##########
    #G.cccc.G#
    #........#
    #LL.ww.LL#
    #LL.ww.LL#
    #..>ww...#
    #...ww...#
    #LL....LL#
    #GLccccLG#
    ##########

    G: recharge
    w: water colour=blue
    c: carpet colour=yellow

A bad legend line fails with one :class:`LayoutError` naming the source, the line (counted in
the text as given, from 1) and the reason. :meth:`Layout.to_text` writes the map and its
legend back (the text :class:`envs.EnvSpec` stores and hashes); :meth:`Layout.to_ascii` draws
the map alone.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

WALL, FLOOR, GOAL, LAVA = "#", ".", "G", "L"
AGENT_DIRS = {">": 0, "v": 1, "<": 2, "^": 3}
LABEL_EMPTY, LABEL_GOAL, LABEL_LAVA = "empty", "atGoal", "lava"
BASE_LABELS = (LABEL_EMPTY, LABEL_GOAL, LABEL_LAVA)
COLOURS = ("red", "green", "blue", "purple", "yellow", "grey")  # MiniGrid's COLOR_NAMES
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_-]*\Z")
_LEGEND_LINE = re.compile(r"\s*[A-Za-z]\s*:")


class LayoutError(ValueError):
    """A malformed layout; the message names the source, and the row and column or the line."""


@dataclass(frozen=True)
class LegendEntry:
    """One legend line: the letter ``char`` (``a``-``z``, ``G`` or ``L``) is called ``label``;
    ``terminal`` cells end the episode; ``colour`` is its MiniGrid floor colour (None: cycled)."""

    char: str
    label: str
    terminal: bool = False
    colour: str | None = None

    def to_line(self) -> str:
        opts = (" terminal" if self.terminal else "") + (f" colour={self.colour}" if self.colour else "")
        return f"{self.char}: {self.label}{opts}"


@dataclass(frozen=True)
class Layout:
    """A parsed layout.

    Attributes:
        name: a short name, used in messages and file names.
        rows: the map, ``rows[y][x]``, with the agent marker replaced by ``.``.
        start: ``(x, y)`` of the agent's start cell.
        start_dir: the agent's start direction (0 right, 1 down, 2 left, 3 up).
        legend: the named letters, sorted by letter (empty for a map without a legend).
    """

    name: str
    rows: tuple[str, ...]
    start: tuple[int, int]
    start_dir: int
    legend: tuple[LegendEntry, ...] = ()

    @property
    def width(self) -> int:
        return len(self.rows[0])

    @property
    def height(self) -> int:
        return len(self.rows)

    def cell(self, x: int, y: int) -> str:
        return self.rows[y][x]

    @property
    def goals(self) -> list[tuple[int, int]]:
        return self._cells(GOAL)

    @property
    def lava(self) -> list[tuple[int, int]]:
        return self._cells(LAVA)

    def _cells(self, ch: str) -> list[tuple[int, int]]:
        return [(x, y) for y, r in enumerate(self.rows) for x, c in enumerate(r) if c == ch]

    def entry(self, char: str) -> LegendEntry | None:
        """The legend entry of ``char``, or None."""
        return next((e for e in self.legend if e.char == char), None)

    @property
    def letters(self) -> tuple[str, ...]:
        """The letters ``a``-``z`` on the map, sorted."""
        return tuple(sorted({c for r in self.rows for c in r if c.islower()}))

    def char_label(self, char: str) -> str:
        """The label of a map character (``#`` has none: ``ValueError``)."""
        e = self.entry(char)
        if e is not None:
            return e.label
        if char == GOAL:
            return LABEL_GOAL
        if char == LAVA:
            return LABEL_LAVA
        if char.islower():
            return char
        if char in (FLOOR, " ") or char in AGENT_DIRS:
            return LABEL_EMPTY
        raise ValueError(f"{char!r} has no label")

    @property
    def goal_label(self) -> str:
        return self.char_label(GOAL)

    @property
    def lava_label(self) -> str:
        return self.char_label(LAVA)

    @property
    def labels(self) -> tuple[str, ...]:
        """The label alphabet: ``empty``, the goal's and lava's labels (``atGoal, lava`` unless the
        legend renames them), then the letters' labels in letter order."""
        return (LABEL_EMPTY, self.goal_label, self.lava_label, *(self.char_label(c) for c in self.letters))

    @property
    def terminal_chars(self) -> frozenset[str]:
        """``G``, ``L`` and the letters the legend marks ``terminal``."""
        return frozenset({GOAL, LAVA} | {e.char for e in self.legend if e.terminal})

    @property
    def terminal_labels(self) -> tuple[str, ...]:
        """The labels of terminal cells: the goal's, lava's, then terminal letters' (letter order)."""
        extra = [self.char_label(c) for c in self.letters if c in self.terminal_chars]
        return (self.goal_label, self.lava_label, *extra)

    def label_at(self, x: int, y: int) -> str:
        return self.char_label(self.rows[y][x])

    def label_grid(self) -> np.ndarray:
        """Label index per cell, shape ``[height, width]`` (walls get -1)."""
        idx = {lab: i for i, lab in enumerate(self.labels)}
        out = np.full((self.height, self.width), -1, dtype=np.int64)
        for y, r in enumerate(self.rows):
            for x, c in enumerate(r):
                if c != WALL:
                    out[y, x] = idx[self.label_at(x, y)]
        return out

    def terminal_grid(self) -> np.ndarray:
        """Bool ``[height, width]``: cells that end the episode (goal, lava, terminal letters)."""
        term = self.terminal_chars
        return np.array([[c in term for c in r] for r in self.rows], dtype=bool)

    def to_ascii(self, agent: tuple[int, int, int] | None = None) -> str:
        """The map as text, without the legend; ``agent=(x, y, dir)`` draws the agent (default:
        the start)."""
        ax, ay, ad = agent if agent is not None else (*self.start, self.start_dir)
        inv = {v: k for k, v in AGENT_DIRS.items()}
        lines = []
        for y, r in enumerate(self.rows):
            chars = list(r)
            if y == ay:
                chars[ax] = inv[ad]
            lines.append("".join(chars))
        return "\n".join(lines)

    def to_text(self) -> str:
        """The map and, after a blank line, its legend: :func:`parse_layout` reads it back to this
        layout. Without a legend it is :meth:`to_ascii`."""
        if not self.legend:
            return self.to_ascii()
        return self.to_ascii() + "\n\n" + "\n".join(e.to_line() for e in self.legend)

    def with_rows(self, name: str, rows: list[str]) -> Layout:
        """Another map with this layout's legend (its entries for letters the map lacks dropped)."""
        on_map = {c for r in rows for c in r}
        keep = [e.to_line() for e in self.legend if e.char in on_map or e.char in (GOAL, LAVA)]
        return parse_layout("\n".join(rows) + ("\n\n" + "\n".join(keep) if keep else ""), name=name)


def parse_layout(text: str, name: str = "<layout>") -> Layout:
    """Parse an ASCII map and its legend (see the module docstring).

    Raises:
        LayoutError: naming ``name``, the row and the column, for ragged rows, an
            unknown character, a border that is not wall, or a missing or repeated
            agent or a missing goal; naming the line, for a bad legend line.
    """
    all_lines = [ln.rstrip("\r") for ln in text.split("\n")]
    first = 0
    while first < len(all_lines) and not all_lines[first].strip():
        first += 1
    end = first
    while end < len(all_lines) and all_lines[end].strip() and not _LEGEND_LINE.match(all_lines[end]):
        end += 1
    # A trailing space or tab is no cell (the border is wall), but editors leave them
    lines = [ln.rstrip(" \t") for ln in all_lines[first:end]]
    legend_lines = [(i + 1, all_lines[i]) for i in range(end, len(all_lines)) if all_lines[i].strip()]
    if not lines or not lines[0]:
        raise LayoutError(f"{name}: the layout is empty")
    width = len(lines[0])
    height = len(lines)
    if width < 3 or height < 3:
        raise LayoutError(f"{name}: a layout needs at least 3x3 cells, got {width}x{height}")
    start: tuple[int, int] | None = None
    start_dir = 0
    rows: list[str] = []
    n_goal = 0
    for y, ln in enumerate(lines):
        at = f"{name}:{first + y + 1}: row {y}"  # the file's line (from 1), the map's row (from 0)
        if len(ln) != width:
            raise LayoutError(f"{at} has {len(ln)} columns but row 0 has {width} (ragged rows)")
        out = []
        for x, c in enumerate(ln):
            if c in AGENT_DIRS:
                if start is not None:
                    raise LayoutError(
                        f"{at}, column {x}: a second agent '{c}' "
                        f"(the first is at row {start[1]}, column {start[0]})"
                    )
                start, start_dir = (x, y), AGENT_DIRS[c]
                c = FLOOR
            elif c == " ":
                c = FLOOR
            elif not (c in (WALL, FLOOR, GOAL, LAVA) or ("a" <= c <= "z")):
                raise LayoutError(f"{at}, column {x}: unknown character {c!r} (use # . G L > v < ^ or a-z)")
            border = x in (0, width - 1) or y in (0, height - 1)
            if border and c != WALL:
                raise LayoutError(f"{at}, column {x}: the border must be wall '#', got {c!r}")
            n_goal += c == GOAL
            out.append(c)
        rows.append("".join(out))
    if start is None:
        raise LayoutError(f"{name}: no agent; mark the start cell with one of > v < ^")
    if n_goal == 0:
        raise LayoutError(f"{name}: no goal; mark at least one cell with G")
    legend = _parse_legend(legend_lines, rows, name)
    return Layout(name=name, rows=tuple(rows), start=start, start_dir=start_dir, legend=legend)


def _parse_legend(lines: list[tuple[int, str]], rows: list[str], name: str) -> tuple[LegendEntry, ...]:
    """The legend entries of ``(line number, text)`` pairs (see the module docstring)."""
    on_map = {c for r in rows for c in r}
    entries: dict[str, tuple[int, LegendEntry]] = {}
    for no, raw in lines:
        where = f"{name}:{no}"
        if ":" not in raw:
            raise LayoutError(
                f"{where}: expected 'X: name [terminal] [colour=C]' in the legend, got {raw.strip()!r}"
            )
        key, _, rest = raw.partition(":")
        char = key.strip()
        if len(char) != 1 or not (char in (GOAL, LAVA) or "a" <= char <= "z"):
            raise LayoutError(f"{where}: {char!r} cannot be named; the legend names a-z, G or L")
        if char in entries:
            raise LayoutError(f"{where}: {char!r} is named twice (first on line {entries[char][0]})")
        if char.islower() and char not in on_map:
            raise LayoutError(f"{where}: {char!r} is not on the map")
        tokens = rest.split()
        if not tokens:
            raise LayoutError(f"{where}: {char!r} has no label name")
        label, options = tokens[0], tokens[1:]
        if not _NAME.match(label):
            raise LayoutError(
                f"{where}: bad label name {label!r} (letters, digits, _ and -, starting with a letter or _)"
            )
        terminal, colour = False, None
        for opt in options:
            if opt == "terminal":
                if char in (GOAL, LAVA):
                    raise LayoutError(f"{where}: {char} is always terminal; drop 'terminal'")
                terminal = True
            elif opt.startswith(("colour=", "color=")):
                colour = opt.partition("=")[2]
                if char in (GOAL, LAVA):
                    raise LayoutError(
                        f"{where}: {char} is drawn as MiniGrid's {'goal' if char == GOAL else 'lava'}; it has no colour"
                    )
                if colour not in COLOURS:
                    raise LayoutError(f"{where}: unknown colour {colour!r} (one of {', '.join(COLOURS)})")
            else:
                raise LayoutError(f"{where}: unknown option {opt!r} (expected terminal or colour=C)")
        entries[char] = (no, LegendEntry(char, label, terminal, colour))
    # Every label distinct: the floor's, the goal's, lava's and every letter's on the map.
    named = {c: e.label for c, (_, e) in entries.items()}
    chars = [GOAL, LAVA, *sorted(c for c in on_map if c.islower())]
    owner: dict[str, str | None] = {LABEL_EMPTY: None}  # label -> its char (None: the floor)
    for c in chars:
        lab = named.get(c, {GOAL: LABEL_GOAL, LAVA: LABEL_LAVA}.get(c, c))
        if lab in owner:
            prev = owner[lab]
            blame = c if c in entries else prev  # one of the two was named in the legend
            other = prev if blame == c else c
            what = "the floor ('.')" if other is None else repr(other)
            raise LayoutError(
                f"{name}:{entries[blame][0]}: the label {lab!r} of {blame!r} is already the label of {what}"
            )
        owner[lab] = c
    return tuple(e for _, (_, e) in sorted(entries.items()))


MAX_LAYOUT_BYTES = 1 << 20


def load_layout(path: str | Path) -> Layout:
    """Read a layout from a UTF-8 text file, gzip-compressed or not (see :func:`parse_layout`).

    Raises:
        LayoutError: naming the file, for a file that cannot be read, is not UTF-8 text, or is
            larger than 1 MiB (no layout is), and for a malformed map.
    """
    import gzip

    p = Path(path)
    try:
        if p.is_dir():
            raise LayoutError(f"{p}: is a folder, not a layout file")
        if p.stat().st_size > MAX_LAYOUT_BYTES:
            raise LayoutError(f"{p}: {p.stat().st_size:,} bytes is too large for a layout (at most 1 MiB)")
        data = p.read_bytes()
        if data[:2] == b"\x1f\x8b":
            data = gzip.decompress(data)
        text = data.decode("utf-8")
    except OSError as e:
        raise LayoutError(f"{p}: cannot read the layout: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise LayoutError(
            f"{p}: not a UTF-8 text file (byte {e.start}: {data[e.start : e.start + 1]!r})"
        ) from None
    return parse_layout(text, name=str(p))


DISTSHIFT1 = parse_layout(
    """
#########
#>.LLL.G#
#..LLL..#
#.......#
#.......#
#.......#
#########
""",
    name="DistShift1",
)

DISTSHIFT2 = parse_layout(
    """
#########
#>.LLL.G#
#.......#
#.......#
#.......#
#..LLL..#
#########
""",
    name="DistShift2",
)

# A shifted layout that blocks DistShift1's trained route along row 3 (and
# DistShift2's along row 2): the only way round is along the bottom row.
DISTSHIFT3 = parse_layout(
    """
#########
#>.LLL.G#
#..LLL..#
#..LLL..#
#..LLL..#
#.......#
#########
""",
    name="DistShift3",
)

# DistShift3 with a harmless waypoint ``a`` on the only way round: the cells under the lava.
# Demonstrations on DistShift1 or 2 never visit an ``a``, so a specification learned from them
# has never seen it (the matched-information comparison reports every method on it).
DISTSHIFT3A = parse_layout(
    """
#########
#>.LLL.G#
#..LLL..#
#..LLL..#
#..LLL..#
#..aaa..#
#########
""",
    name="DistShift3a",
)

# The drying-off task (Vazquez-Chanlatte et al., NeurIPS 2018) as wombats builds it in MiniGrid:
# ``LavaComparison(drying_off_task=True)`` of watakandai/wombats, systems/minigrid.py (10x10, agent
# at (3, 5) facing east; green floor at the four corners is the recharge station, a 2x4 block of
# water in the middle, a carpet strip of four cells at the top and at the bottom, lava blocks
# beside them). Here the recharge cells are the goal (terminal, rewarded); in wombats they are
# floor and the episode goes on.
_DRYING_LEGEND = "\n\nG: recharge\nw: water colour=blue\nc: carpet colour=yellow"
LAVA_COMPARISON = parse_layout(
    """
##########
#G.cccc.G#
#........#
#LL.ww.LL#
#LL.ww.LL#
#..>ww...#
#...ww...#
#LL....LL#
#GLccccLG#
##########
"""
    + _DRYING_LEGEND,
    name="LavaComparison",
)

# wombats' ``AlternateLavaComparison(narrow=False)`` (``_AllCorridorsOpen_Wide``), 20x13: the agent
# at (2, 11) facing east, a lava column beside it, a maze of water corridors, one carpet cell and
# one recharge cell at the right.
ALTERNATE_LAVA_COMPARISON_WIDE = parse_layout(
    """
####################
#..................#
#..................#
#..L..###########..#
#..L..wwwwwwwwww#..#
#..L..wwwwwwwwww#..#
#..L..########ww#..#
#..L..#wwwwwwwww#.c#
#..L..#wwwwwwwww#..#
#.....#ww########..#
#.....#wwwwwwww....#
#.>...#wwwwwwww...G#
####################
"""
    + _DRYING_LEGEND,
    name="AlternateLavaComparisonWide",
)

# wombats' ``AlternateLavaComparison(narrow=True)`` (``_AllCorridorsOpen_Narrow``). wombats draws it
# 20x9 with its carpet and recharge cells at x = 19, on the outer wall (its MiniGrid lets
# ``put_obj`` overwrite the border). Our border must be wall, so the map is 21x9: those two cells
# stay at x = 19, in alcoves reached from x = 18, and x = 20 is the wall.
ALTERNATE_LAVA_COMPARISON_NARROW = parse_layout(
    """
#####################
#..................##
#.L.##############.##
#.L.wwwwwwwwwwwww#.##
#.L.############w#.##
#.L.#wwwwwwwwwwww#.c#
#...#w############.##
#.>.#wwwwwwwwwww...G#
#####################
"""
    + _DRYING_LEGEND,
    name="AlternateLavaComparisonNarrow",
)

# Ordered waypoints: visit a, then b, then the goal. The optimal route passes the centre facing
# west twice (towards a, and back from b before turning right to the goal).
WAYPOINTS = parse_layout(
    """
#########
####G####
#a..^..b#
#########
""",
    name="Waypoints",
)

# A larger version with lava beside the waypoints: the route goes round below the lava, and
# passes the start cell facing north twice (first turning away, last going to the goal).
WAYPOINTS_LAVA = parse_layout(
    """
###########
#####G#####
#a.L.^.L.b#
#..L...L..#
#.........#
###########
""",
    name="WaypointsLava",
)

LAYOUTS: dict[str, Layout] = {
    lay.name: lay
    for lay in (
        DISTSHIFT1,
        DISTSHIFT2,
        DISTSHIFT3,
        DISTSHIFT3A,
        LAVA_COMPARISON,
        ALTERNATE_LAVA_COMPARISON_WIDE,
        ALTERNATE_LAVA_COMPARISON_NARROW,
        WAYPOINTS,
        WAYPOINTS_LAVA,
    )
}


def get_layout(name_or_path: str | Layout) -> Layout:
    """A built-in layout by name (``DistShift1``...), a layout file's path, or the
    map itself as text (any string with a newline)."""
    if isinstance(name_or_path, Layout):
        return name_or_path
    if "\n" in name_or_path:
        return parse_layout(name_or_path)
    if name_or_path in LAYOUTS:
        return LAYOUTS[name_or_path]
    if not name_or_path.strip():  # Path("") is the current folder
        raise LayoutError(
            f"no env given ({name_or_path!r}): name an env id, a built-in layout ({', '.join(LAYOUTS)}) or a layout file"
        )
    p = Path(name_or_path)
    if p.exists():
        return load_layout(p)
    raise LayoutError(f"{name_or_path}: not a built-in layout ({', '.join(LAYOUTS)}) nor a layout file")
