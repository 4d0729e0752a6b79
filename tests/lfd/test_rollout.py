"""lfd.rollout's helpers."""

import subprocess
import sys
from fractions import Fraction

from lfd.rollout import total_variation

# 40 distinct traces with uneven counts: enough terms that a float sum in another order differs
# in its last digit (the comparison's fidelity_tv did between two processes: 0.006000000000000002
# and 0.006000000000000001).
A = [(f"l{i}", "atGoal") for i in range(40) for _ in range(1 + i % 7)]
B = [(f"l{i}", "atGoal") for i in range(5, 45) for _ in range(1 + i % 5)]

SNIPPET = f"""
from lfd.rollout import total_variation
A = {A!r}
B = {B!r}
print(repr(total_variation(A, B)))
"""


def test_total_variation_is_the_exact_value_in_every_process():
    """The exact value, rounded once; the same digits whatever Python's string-hash salt (which
    orders the set of traces the sum runs over)."""
    ca = {x: A.count(x) for x in set(A)}
    cb = {x: B.count(x) for x in set(B)}
    exact = Fraction(1, 2) * sum(
        abs(Fraction(ca.get(x, 0), len(A)) - Fraction(cb.get(x, 0), len(B))) for x in set(ca) | set(cb)
    )
    assert total_variation(A, B) == float(exact)
    assert total_variation(A, A) == 0.0 and total_variation(A, [("x",)]) == 1.0
    got = {
        subprocess.run(
            [sys.executable, "-c", SNIPPET],
            env={"PYTHONHASHSEED": str(salt), "PATH": ""},
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        for salt in range(6)
    }
    assert got == {f"{float(exact)!r}\n"}
