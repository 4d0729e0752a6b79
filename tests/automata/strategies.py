"""Hypothesis strategies: random PDFAs."""

import numpy as np
from hypothesis import strategies as st

from automata import PDFA


@st.composite
def pdfas(draw, max_states=4, max_symbols=3):
    Q = draw(st.integers(1, max_states))
    K = draw(st.integers(1, max_symbols))
    alphabet = tuple("abcdefgh"[:K])
    P = np.zeros((Q, K))
    delta = np.full((Q, K), -1, dtype=np.int64)
    F = np.zeros(Q)
    for q in range(Q):
        w = np.array(draw(st.lists(st.integers(0, 4), min_size=K + 1, max_size=K + 1)), dtype=float)
        if q == Q - 1 or w[-1] == 0:
            w[-1] += 1  # some stop mass, so that traces end
        w = w / w.sum()
        P[q], F[q] = w[:K], w[K]
        for x in range(K):
            if P[q, x] > 0:
                delta[q, x] = draw(st.integers(0, Q - 1))
    return PDFA(alphabet, delta, P, F, 0)


words = st.lists(st.sampled_from(list("abcz")), max_size=6)
