"""Compiled (numba) kernels of :mod:`automata`, imported on first use.

Kept apart so that ``import automata`` does not import numba (about 0.15 s of
start-up for every command). Each kernel is documented where it is used:

* :func:`build_trie`, :func:`canonical_order`: :mod:`automata.fpta`;
* :func:`red_blue` and its helpers: :mod:`automata.merging`;
* :func:`smoothed_log_probs`: :mod:`automata.smoothing`;
* :func:`gather`: :mod:`automata.select`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from automata.merging import HOEFFDING, KL_PER_STATE


@njit(cache=True, nogil=True)
def build_trie(codes, offsets, weights, negs, K):
    """Trie in creation order: node ids in order of first occurrence of their prefix.

    Distinct trace ``i`` is accepted ``weights[i]`` times and rejected ``negs[i]`` times; only
    the accepted ones are counted in ``count`` and ``stops``, the rejected ones in ``neg`` (at
    the node where they end)."""
    N = codes.shape[0]
    bits = 4
    while (1 << bits) < 2 * (N + 1):
        bits += 1
    cap = 1 << bits
    mask = cap - 1
    shift = np.uint64(64 - bits)
    keys = np.full(cap, -1, dtype=np.int64)
    vals = np.zeros(cap, dtype=np.int64)
    parent = np.empty(N + 1, dtype=np.int64)
    sym = np.empty(N + 1, dtype=np.int64)
    count = np.zeros(N + 1, dtype=np.int64)
    stops = np.zeros(N + 1, dtype=np.int64)
    neg = np.zeros(N + 1, dtype=np.int64)
    parent[0] = -1
    sym[0] = -1
    M = 1
    for i in range(offsets.shape[0] - 1):
        w = weights[i]
        node = 0
        count[0] += w
        for j in range(offsets[i], offsets[i + 1]):
            x = codes[j]
            key = node * K + x
            slot = np.int64((np.uint64(key) * np.uint64(0x9E3779B97F4A7C15)) >> shift)
            while True:
                k = keys[slot]
                if k == key:
                    node = vals[slot]
                    break
                if k == -1:
                    keys[slot] = key
                    vals[slot] = M
                    parent[M] = node
                    sym[M] = x
                    node = M
                    M += 1
                    break
                slot = (slot + 1) & mask
            count[node] += w
        stops[node] += w
        neg[node] += negs[i]
    return parent[:M].copy(), sym[:M].copy(), count[:M].copy(), stops[:M].copy(), neg[:M].copy()


@njit(cache=True, nogil=True)
def canonical_order(parent, sym, count, stops, neg):
    """Renumber a creation-order trie breadth-first, children in symbol order."""
    M = parent.shape[0]
    # Children of each node in creation order (= order of first occurrence): counting sort.
    nkids = np.zeros(M + 1, dtype=np.int64)
    for n in range(1, M):
        nkids[parent[n] + 1] += 1
    ptr = np.cumsum(nkids)
    fill = ptr[:-1].copy()
    kids = np.empty(max(M - 1, 1), dtype=np.int64)
    for n in range(1, M):
        p = parent[n]
        kids[fill[p]] = n
        fill[p] += 1
    new_of = np.empty(M, dtype=np.int64)
    old_of = np.empty(M, dtype=np.int64)
    new_of[0] = 0
    old_of[0] = 0
    first_child = np.zeros(M, dtype=np.int64)
    n_children = np.zeros(M, dtype=np.int64)
    nxt = 1
    for i in range(M):  # old_of[i] is filled before it is read: BFS
        o = old_of[i]
        a, b = ptr[o], ptr[o + 1]
        first_child[i] = nxt
        n_children[i] = b - a
        if b - a == 1:
            c = kids[a]
            new_of[c] = nxt
            old_of[nxt] = c
            nxt += 1
        elif b > a:
            order = np.argsort(sym[kids[a:b]])
            for j in range(b - a):
                c = kids[a + order[j]]
                new_of[c] = nxt
                old_of[nxt] = c
                nxt += 1
    new_parent = np.empty(M, dtype=np.int64)
    new_sym = np.empty(M, dtype=np.int64)
    depth = np.zeros(M, dtype=np.int64)
    new_count = np.empty(M, dtype=np.int64)
    new_stops = np.empty(M, dtype=np.int64)
    new_neg = np.empty(M, dtype=np.int64)
    insertion = np.zeros(M, dtype=np.int64)
    for i in range(M):
        o = old_of[i]
        new_sym[i] = sym[o]
        new_count[i] = count[o]
        new_stops[i] = stops[o]
        new_neg[i] = neg[o]
        if i == 0:
            new_parent[i] = -1
        else:
            new_parent[i] = new_of[parent[o]]
            depth[i] = depth[new_parent[i]] + 1
        # Children in creation order, as new ids.
        a = ptr[o]
        for j in range(ptr[o + 1] - a):
            insertion[first_child[i] + j] = new_of[kids[a + j]]
    return new_parent, new_sym, depth, first_child, n_children, new_count, new_stops, insertion, new_neg


@njit(cache=True, nogil=True)
def _xlogx_table(n):
    """``c log c`` for the counts ``0 <= c < n``, looked up by :func:`_g`."""
    xlx = np.zeros(n)
    for c in range(1, n):
        xlx[c] = c * math.log(c)
    return xlx


@njit(cache=True, nogil=True, inline="always")
def _g(c, xlx):
    if c < xlx.shape[0]:
        return xlx[c]
    return c * math.log(c)


@njit(cache=True, nogil=True)
def _hoeffding_compatible(a, b, sym, first_child, n_children, count, stops, log_term, stack):
    """aalpy's ``compatibility_test`` on the original tree: the Hoeffding test at every
    pair of nodes reached by the same string from ``a`` and from ``b``."""
    stack[0, 0] = a
    stack[0, 1] = b
    sp = 1
    while sp > 0:
        sp -= 1
        u = stack[sp, 0]
        v = stack[sp, 1]
        n1 = count[u]
        n2 = count[v]
        bound = (math.sqrt(1 / n1) + math.sqrt(1 / n2)) * log_term
        if (stops[u] > 0 or stops[v] > 0) and abs(stops[u] / n1 - stops[v] / n2) > bound:
            return False
        i = first_child[u]
        iend = i + n_children[u]
        j = first_child[v]
        jend = j + n_children[v]
        while i < iend or j < jend:
            if j >= jend or (i < iend and sym[i] < sym[j]):
                if count[i] / n1 > bound:
                    return False
                i += 1
            elif i >= iend or sym[j] < sym[i]:
                if count[j] / n2 > bound:
                    return False
                j += 1
            else:
                if abs(count[i] / n1 - count[j] / n2) > bound:
                    return False
                if count[i] > 0 and count[j] > 0:  # (nodes of rejected traces only count 0)
                    stack[sp, 0] = i
                    stack[sp, 1] = j
                    sp += 1
                i += 1
                j += 1
    return True


@njit(cache=True, nogil=True)
def _subtree_size(b, head, slot_next, slot_child, stack):
    """Nodes in the current tree below (and including) the non-red node ``b``."""
    stack[0] = b
    sp = 1
    size = 0
    while sp > 0:
        sp -= 1
        n = stack[sp]
        size += 1
        s = head[n]
        while s != -1:
            stack[sp] = slot_child[s]
            sp += 1
            s = slot_next[s]
    return size


@njit(cache=True, nogil=True)
def _stop_loss(s1, n1, s2, n2, xlx):
    """The loss of merging two nodes counting only "stop" against "go on": a lower bound
    on the loss over all outcomes (coarsening outcomes never increases it)."""
    a = _g(s1, xlx) + _g(n1 - s1, xlx) - _g(n1, xlx)
    b = _g(s2, xlx) + _g(n2 - s2, xlx) - _g(n2, xlx)
    m = _g(s1 + s2, xlx) + _g(n1 + n2 - s1 - s2, xlx) - _g(n1 + n2, xlx)
    return a + b - m


@njit(cache=True, nogil=True)
def _first_loss(r, b, head, slot_next, slot_count, sym, stop, total, xlx):
    """Log-likelihood lost by merging the counts of ``b`` alone into ``r`` (>= 0)."""
    d = _g(stop[r] + stop[b], xlx) - _g(stop[r], xlx) - _g(stop[b], xlx)
    d -= _g(total[r] + total[b], xlx) - _g(total[r], xlx) - _g(total[b], xlx)
    s = head[b]
    while s != -1:
        x = sym[s]
        st = head[r]
        while st != -1 and sym[st] != x:
            st = slot_next[st]
        if st != -1:
            a_, b_ = slot_count[st], slot_count[s]
            d += _g(a_ + b_, xlx) - _g(a_, xlx) - _g(b_, xlx)
        s = slot_next[s]
    return -d


@njit(cache=True, nogil=True)
def _heap_push(heap, size, x):
    i = size
    heap[i] = x
    while i > 0:
        p = (i - 1) >> 1
        if heap[p] <= x:
            break
        heap[i] = heap[p]
        i = p
    heap[i] = x
    return size + 1


@njit(cache=True, nogil=True)
def _heap_pop(heap, size):
    top = heap[0]
    size -= 1
    x = heap[size]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and heap[c + 1] < heap[c]:
            c += 1
        if heap[c] >= x:
            break
        heap[i] = heap[c]
        i = c
    if size > 0:
        heap[i] = x
    return top, size


@njit(cache=True, nogil=True)
def red_blue(
    sym,
    first_child,
    n_children,
    insertion,
    count,
    stops,
    neg,
    K,
    test,
    log_term,
    alpha,
    same_symbol,
    constrained,
    max_red,
):
    M = sym.shape[0]
    n_traces = count[0]
    # --- the mutable automaton: slot s is the edge into original node s --------------
    slot_child = np.arange(M)
    slot_count = count.copy()
    slot_next = np.full(M, -1, dtype=np.int64)
    head = np.full(M, -1, dtype=np.int64)
    tail = np.full(M, -1, dtype=np.int64)
    for n in range(M):
        prev = -1
        for j in range(n_children[n]):
            c = insertion[first_child[n] + j]
            if prev == -1:
                head[n] = c
            else:
                slot_next[prev] = c
            prev = c
        tail[n] = prev
    stop = stops.copy()
    total = count.copy()
    # Rejected traces ending in each block, and the nodes absorbed into another (constrained only).
    rej = neg.copy()
    dead = np.zeros(M, dtype=np.bool_)
    is_red = np.zeros(M, dtype=np.bool_)
    is_red[0] = True
    n_red = 1
    # Red states per group (the last symbol, or one group), as lists sorted by id.
    G = K + 1 if same_symbol else 1
    red_head = np.full(G, -1, dtype=np.int64)
    red_next = np.full(M, -1, dtype=np.int64)
    if not same_symbol:
        red_head[0] = 0
    # A node may be pushed twice when constrained (see merging), hence 2 M.
    heap = np.empty(2 * M if constrained else M, dtype=np.int64)
    hsize = 0
    s = head[0]
    while s != -1:
        hsize = _heap_push(heap, hsize, slot_child[s])
        s = slot_next[s]
    # Work space: compatibility pairs, fold frames, the undo log, new blue states.
    pairs = np.empty((M, 2), dtype=np.int64)
    frame_t = np.empty(M, dtype=np.int64)
    frame_c = np.empty(M, dtype=np.int64)
    frame_s = np.empty(M, dtype=np.int64)
    logging = test == KL_PER_STATE
    undo = logging or constrained
    nlog = 3 * M + 8 if undo else 1
    log_kind = np.empty(nlog, dtype=np.int64)
    log_a = np.empty(nlog, dtype=np.int64)
    log_b = np.empty(nlog, dtype=np.int64)
    log_c = np.empty(nlog, dtype=np.int64)
    log_d = np.empty(nlog, dtype=np.int64)
    log_e = np.empty(nlog, dtype=np.int64)
    newblue = np.empty(2 * M, dtype=np.int64)
    budget = 0.0
    xlx = _xlogx_table(min(n_traces + 1, 1 << 20) if logging else 1)

    while hsize > 0:
        b, hsize = _heap_pop(heap, hsize)
        if constrained and (is_red[b] or dead[b] or total[b] == 0):
            # Pushed twice, or reached by rejected traces only: not a state (yet).
            continue
        g = sym[b] if same_symbol else 0
        r = red_head[g]
        merged = False
        if logging:
            # The number of nodes below b bounds the states a merge of b can remove.
            size_b = _subtree_size(b, head, slot_next, slot_child, frame_t)
            budget = alpha * n_traces * size_b
        while r != -1:
            if test == HOEFFDING:
                if not _hoeffding_compatible(
                    r, b, sym, first_child, n_children, count, stops, log_term, pairs
                ):
                    r = red_next[r]
                    continue
            elif (
                _stop_loss(stop[r], total[r], stop[b], total[b], xlx) >= budget
                or _first_loss(r, b, head, slot_next, slot_count, sym, stop, total, xlx) >= budget
            ):
                # Merging b's own counts into r already loses more likelihood than any
                # fold of b's subtree may (the loss only grows as blocks are merged).
                r = red_next[r]
                continue
            # --- merge b into r: redirect the edge into b, then fold ------------------
            nl = 0
            nb = 0
            dll = 0.0
            conflict = False
            if undo:
                log_kind[nl] = 4
                log_a[nl] = b
                log_b[nl] = slot_child[b]
                nl += 1
            slot_child[b] = r
            steps = 0
            fsp = 0
            t, c = r, b
            while True:
                # Absorb c into t: the stop count, the total and the rejected ends.
                if total[c] > 0 or not constrained:
                    steps += 1
                if undo:
                    if logging:
                        dll += _g(stop[t] + stop[c], xlx) - _g(stop[t], xlx) - _g(stop[c], xlx)
                        dll -= _g(total[t] + total[c], xlx) - _g(total[t], xlx) - _g(total[c], xlx)
                    log_kind[nl] = 1
                    log_a[nl] = t
                    log_b[nl] = stop[c]
                    log_c[nl] = total[c]
                    log_d[nl] = c
                    log_e[nl] = rej[c]
                    nl += 1
                stop[t] += stop[c]
                total[t] += total[c]
                if constrained:
                    rej[t] += rej[c]
                    dead[c] = True
                    if stop[t] > 0 and rej[t] > 0:
                        # The merged automaton would accept a rejected training trace.
                        conflict = True
                        break
                frame_t[fsp] = t
                frame_c[fsp] = c
                frame_s[fsp] = head[c]
                fsp += 1
                # Walk the frames until a child is to be folded (or all are done).
                pushed = False
                while fsp > 0 and not pushed:
                    top = fsp - 1
                    s = frame_s[top]
                    if s == -1:
                        fsp -= 1
                        continue
                    frame_s[top] = slot_next[s]
                    t = frame_t[top]
                    x = sym[s]
                    st = head[t]
                    pv = -1
                    while st != -1 and sym[st] != x:
                        pv = st
                        st = slot_next[st]
                    if st != -1 and constrained and slot_count[st] == 0 and slot_count[s] > 0:
                        # t's x-child was reached by rejected traces only: c's x-child takes its
                        # place in t's list and absorbs it, so that every state is a node of
                        # accepted traces (whose original subtree the test compares) and the
                        # edge into a node n stays slot n.
                        if undo:
                            log_kind[nl] = 5
                            log_a[nl] = t
                            log_b[nl] = pv
                            log_c[nl] = st
                            log_d[nl] = s
                            log_e[nl] = slot_next[s]
                            nl += 1
                        slot_next[s] = slot_next[st]
                        if pv == -1:
                            head[t] = s
                        else:
                            slot_next[pv] = s
                        if tail[t] == st:
                            tail[t] = s
                        if is_red[t]:  # out of a red state: a new blue state
                            newblue[nb] = slot_child[s]
                            nb += 1
                        if frame_s[top] == -1:
                            fsp -= 1
                        t = slot_child[s]
                        c = slot_child[st]
                        pushed = True
                    elif st != -1:
                        if undo:
                            a_, b_ = slot_count[st], slot_count[s]
                            if logging:
                                dll += _g(a_ + b_, xlx) - _g(a_, xlx) - _g(b_, xlx)
                            log_kind[nl] = 0
                            log_a[nl] = st
                            log_b[nl] = b_
                            nl += 1
                        slot_count[st] += slot_count[s]
                        if frame_s[top] == -1:
                            fsp -= 1  # nothing left in this frame: drop it first
                        t = slot_child[st]
                        c = slot_child[s]
                        pushed = True
                    else:
                        # c's x-child moves to t.
                        old_tail = tail[t]
                        if undo:
                            log_kind[nl] = 3
                            log_a[nl] = s
                            log_b[nl] = slot_next[s]
                            log_c[nl] = t
                            log_d[nl] = old_tail
                            nl += 1
                        if old_tail == -1:
                            head[t] = s
                        else:
                            slot_next[old_tail] = s
                        tail[t] = s
                        slot_next[s] = -1
                        if is_red[t]:
                            newblue[nb] = slot_child[s]
                            nb += 1
                if not pushed:
                    break
            accept = not conflict
            if logging and accept:
                # MDI: KL increase per trace, per state removed.
                accept = (-dll / n_traces) / steps < alpha
            if not accept:
                for k in range(nl - 1, -1, -1):
                    kind = log_kind[k]
                    if kind == 0:
                        slot_count[log_a[k]] -= log_b[k]
                    elif kind == 1:
                        stop[log_a[k]] -= log_b[k]
                        total[log_a[k]] -= log_c[k]
                        if constrained:
                            rej[log_a[k]] -= log_e[k]
                            dead[log_d[k]] = False
                    elif kind == 5:
                        t = log_a[k]
                        pv = log_b[k]
                        st = log_c[k]
                        s = log_d[k]
                        if pv == -1:
                            head[t] = st
                        else:
                            slot_next[pv] = st
                        if tail[t] == s:
                            tail[t] = st
                        slot_next[s] = log_e[k]
                    elif kind == 3:
                        s = log_a[k]
                        t = log_c[k]
                        old_tail = log_d[k]
                        slot_next[s] = log_b[k]
                        if old_tail == -1:
                            head[t] = -1
                        else:
                            slot_next[old_tail] = -1
                        tail[t] = old_tail
                    else:
                        slot_child[log_a[k]] = log_b[k]
            if accept:
                for k in range(nb):
                    hsize = _heap_push(heap, hsize, newblue[k])
                merged = True
                break
            r = red_next[r]
        if not merged:
            n_red += 1
            if max_red >= 0 and n_red > max_red:
                return (
                    np.zeros(0, dtype=np.int64),
                    np.zeros((0, K), dtype=np.int64),
                    np.zeros((0, K), dtype=np.int64),
                    np.zeros(0, dtype=np.int64),
                )
            is_red[b] = True
            # Insert b into its group's sorted red list.
            if red_head[g] == -1 or red_head[g] > b:
                red_next[b] = red_head[g]
                red_head[g] = b
            else:
                p = red_head[g]
                while red_next[p] != -1 and red_next[p] < b:
                    p = red_next[p]
                red_next[b] = red_next[p]
                red_next[p] = b
            s = head[b]
            while s != -1:
                hsize = _heap_push(heap, hsize, slot_child[s])
                s = slot_next[s]

    red = np.flatnonzero(is_red)
    R = red.shape[0]
    index = np.full(M, -1, dtype=np.int64)
    for i in range(R):
        index[red[i]] = i
    counts = np.zeros((R, K), dtype=np.int64)
    targets = np.full((R, K), -1, dtype=np.int64)
    out_stops = np.zeros(R, dtype=np.int64)
    for i in range(R):
        n = red[i]
        out_stops[i] = stop[n]
        s = head[n]
        while s != -1:
            if slot_count[s] > 0:  # edges of rejected traces only are not transitions
                counts[i, sym[s]] = slot_count[s]
                targets[i, sym[s]] = index[slot_child[s]]
            s = slot_next[s]
    return red, counts, targets, out_stops


@njit(cache=True, nogil=True)
def smoothed_log_probs(codes, offsets, delta, P, F, q0, u, lam, per_state):
    n = offsets.shape[0] - 1
    K = P.shape[1]
    out = np.empty(n)
    log_lam = math.log(lam)
    log_keep = math.log1p(-lam)
    for i in range(n):
        if per_state:
            q = q0
            lp = 0.0
            for j in range(offsets[i], offsets[i + 1]):
                x = codes[j]
                if q < 0:
                    lp += math.log(u[x])
                elif x >= K or delta[q, x] < 0:
                    lp += math.log(lam * u[x])
                    q = -1
                else:
                    lp += math.log((1 - lam) * P[q, x] + lam * u[x])
                    q = delta[q, x]
            if q < 0:
                lp += math.log(u[K])
            else:
                lp += math.log((1 - lam) * F[q] + lam * u[K])
            out[i] = lp
        else:
            q = q0
            la = 0.0
            lu = 0.0
            for j in range(offsets[i], offsets[i + 1]):
                x = codes[j]
                lu += math.log(u[x])
                if q >= 0:
                    if x >= K or delta[q, x] < 0:
                        q = -1
                    else:
                        la += math.log(P[q, x])
                        q = delta[q, x]
            lu += math.log(u[K])
            if q >= 0 and F[q] > 0:
                la += math.log(F[q])
                a = log_keep + la
                b = log_lam + lu
                m = max(a, b)
                out[i] = m + math.log(math.exp(a - m) + math.exp(b - m))
            else:
                out[i] = log_lam + lu
    return out


@njit(cache=True, nogil=True)
def gather(codes, offsets, idx):
    lens = np.empty(idx.shape[0], dtype=np.int64)
    for i in range(idx.shape[0]):
        lens[i] = offsets[idx[i] + 1] - offsets[idx[i]]
    out_off = np.zeros(idx.shape[0] + 1, dtype=np.int64)
    for i in range(idx.shape[0]):
        out_off[i + 1] = out_off[i] + lens[i]
    out = np.empty(out_off[-1], dtype=codes.dtype)
    for i in range(idx.shape[0]):
        out[out_off[i] : out_off[i + 1]] = codes[offsets[idx[i]] : offsets[idx[i] + 1]]
    return out, out_off


@njit(cache=True, nogil=True)
def _edsm_fold(r, b, p, x, C, lab, K, stack, log_c, log_l, commit, live):
    """Fold blue ``b`` (the ``x``-child of red ``p``) into red ``r`` (:mod:`automata.edsm`).

    Returns the EDSM score (labelled nodes merged with an equal label) or -1 on a conflict (an
    accepting and a rejecting node in one state). Without ``commit`` every change is undone.
    ``live[n]`` (``[M]`` bool, whether accepted traces reach node ``n``'s state, for
    :func:`edsm`'s sinks) is updated by a committed fold only, and never undone."""
    K = C.shape[1]
    n_c = 0
    n_l = 0
    log_c[0, 0] = p * K + x
    log_c[0, 1] = C[p, x]
    n_c = 1
    C[p, x] = r
    top = 0
    stack[0, 0] = r
    stack[0, 1] = b
    top = 1
    score = 0
    ok = True
    while top > 0:
        top -= 1
        q = stack[top, 0]
        n = stack[top, 1]
        ln = lab[n]
        if ln != 0:
            lq = lab[q]
            if lq == 0:
                log_l[n_l, 0] = q
                log_l[n_l, 1] = lq
                n_l += 1
                lab[q] = ln
            elif lq != ln:
                ok = False
                break
            else:
                score += 1
        if commit and live[n]:
            live[q] = True
        for y in range(K):
            c = C[n, y]
            if c < 0:
                continue
            d = C[q, y]
            if d >= 0:
                stack[top, 0] = d
                stack[top, 1] = c
                top += 1
            else:
                log_c[n_c, 0] = q * K + y
                log_c[n_c, 1] = d
                n_c += 1
                C[q, y] = c
    if not ok or not commit:
        for i in range(n_l - 1, -1, -1):
            lab[log_l[i, 0]] = log_l[i, 1]
        for i in range(n_c - 1, -1, -1):
            f = log_c[i, 0]
            C[f // K, f % K] = log_c[i, 1]
    return score if ok else -1


@njit(cache=True, nogil=True)
def _edsm_fold_h(r, b, p, x, C, lab, stack, log_c, log_l, commit, cnt, stp, ec, log_n, log_e, log_term, chi):
    """:func:`_edsm_fold` that also refuses (``-inf``) the merge when a folded pair ``(q, n)`` fails
    ALERGIA's Hoeffding test on the current automaton's accepted-trace counts (``cnt``: traces
    arriving, ``stp``: ending, ``ec[q, y]``: taking edge ``y``), which the fold adds up (and logs,
    to undo them with the rest), and whose score also adds ``min(cnt[q], cnt[n])`` for every pair
    the test passed (the accepted traces' evidence for the merge; a pair where either count is 0
    is not tested and adds nothing).

    ``chi`` (``[K + 1]`` float; empty for the Hoeffding test): ``edsm-lr``'s test and score
    (:mod:`automata.edsm`). The pair's counts are tested with the likelihood-ratio (G) test
    instead, refused when ``G > chi[d]`` for ``d`` degrees of freedom (the outcomes, the stop
    and the symbols, either count has, less one; not tested when ``d == 0``), and the score takes
    off, for every symbol only one of the two has, the traces the other would be expected to
    have taken on it (its count times the frequency on the side that has it), so it may be below
    0. Returns the score as a float, ``-inf`` on a refusal or a conflict."""
    K = C.shape[1]
    use_lr = chi.shape[0] > 0
    n_l = 0
    n_n = 0
    n_e = 0
    log_c[0, 0] = p * K + x
    log_c[0, 1] = C[p, x]
    n_c = 1
    C[p, x] = r
    stack[0, 0] = r
    stack[0, 1] = b
    top = 1
    score = 0.0
    ok = True
    while top > 0:
        top -= 1
        q = stack[top, 0]
        n = stack[top, 1]
        n1 = cnt[q]
        n2 = cnt[n]
        if n1 > 0 and n2 > 0:
            if use_lr:
                g = 0.0
                dof = -1
                for y in range(K + 1):
                    a1 = ec[q, y] if y < K else stp[q]
                    a2 = ec[n, y] if y < K else stp[n]
                    if a1 > 0:
                        g += a1 * math.log(a1 / n1)
                    if a2 > 0:
                        g += a2 * math.log(a2 / n2)
                    if a1 + a2 > 0:
                        g -= (a1 + a2) * math.log((a1 + a2) / (n1 + n2))
                        dof += 1
                    if y < K:
                        if a1 > 0 and a2 == 0:
                            score -= n2 * a1 / n1
                        elif a2 > 0 and a1 == 0:
                            score -= n1 * a2 / n2
                if dof > 0 and 2 * g > chi[dof]:
                    ok = False
                    break
            else:
                bound = (math.sqrt(1 / n1) + math.sqrt(1 / n2)) * log_term
                if abs(stp[q] / n1 - stp[n] / n2) > bound:
                    ok = False
                    break
                for y in range(K):
                    if abs(ec[q, y] / n1 - ec[n, y] / n2) > bound:
                        ok = False
                        break
                if not ok:
                    break
            score += min(n1, n2)
        ln = lab[n]
        if ln != 0:
            lq = lab[q]
            if lq == 0:
                log_l[n_l, 0] = q
                log_l[n_l, 1] = lq
                n_l += 1
                lab[q] = ln
            elif lq != ln:
                ok = False
                break
            else:
                score += 1
        log_n[n_n, 0] = q
        log_n[n_n, 1] = cnt[q]
        log_n[n_n, 2] = stp[q]
        n_n += 1
        cnt[q] += cnt[n]
        stp[q] += stp[n]
        for y in range(K):
            c = C[n, y]
            if c < 0:
                continue
            log_e[n_e, 0] = q * K + y
            log_e[n_e, 1] = ec[q, y]
            n_e += 1
            d = C[q, y]
            if d >= 0:
                ec[q, y] += ec[n, y]
                stack[top, 0] = d
                stack[top, 1] = c
                top += 1
            else:
                ec[q, y] = ec[n, y]
                log_c[n_c, 0] = q * K + y
                log_c[n_c, 1] = d
                n_c += 1
                C[q, y] = c
    if not ok or not commit:
        for i in range(n_l - 1, -1, -1):
            lab[log_l[i, 0]] = log_l[i, 1]
        for i in range(n_c - 1, -1, -1):
            f = log_c[i, 0]
            C[f // K, f % K] = log_c[i, 1]
        for i in range(n_n - 1, -1, -1):
            cnt[log_n[i, 0]] = log_n[i, 1]
            stp[log_n[i, 0]] = log_n[i, 2]
        for i in range(n_e - 1, -1, -1):
            f = log_e[i, 0]
            ec[f // K, f % K] = log_e[i, 1]
    return score if ok else -np.inf


@njit(cache=True, nogil=True)
def _edsm_setup(first_child, n_children, sym, stops, neg, K, count, use_h):
    """The prefix tree as :func:`edsm` merges it, and the logs its folds undo with: ``(C, lab,
    live, cnt, stp, ec, log_n, log_e, stack, log_c, log_l)``. ``C[n, x]``, the ``x``-child of
    node ``n`` (-1 if none); ``lab[n]``, 1 where an accepted trace ends, 2 where only rejected
    ones do, else 0; ``live[n]``, whether an accepted trace reaches it; ``cnt`` and ``stp``
    (``[M]``) and ``ec`` (``[M, K]``; one row when ``use_h`` is False, as the logs ``log_n`` and
    ``log_e``): ``edsm-hoeffding``'s counts, the accepted traces arriving at, ending at and leaving
    each node on each symbol."""
    M = first_child.shape[0]
    cnt = count.copy()
    stp = stops.copy()
    ec = np.zeros((M if use_h else 1, K), dtype=np.int64)
    if use_h:
        for n in range(M):
            for j in range(n_children[n]):
                c = first_child[n] + j
                ec[n, sym[c]] = count[c]
    log_n = np.empty((M + 1, 3) if use_h else (1, 3), dtype=np.int64)
    log_e = np.empty((M + 1, 2) if use_h else (1, 2), dtype=np.int64)  # one row per folded tree edge
    C = np.full((M, K), -1, dtype=np.int64)
    for n in range(M):
        for j in range(n_children[n]):
            c = first_child[n] + j
            C[n, sym[c]] = c
    live = count > 0
    lab = np.zeros(M, dtype=np.int8)
    for n in range(M):
        if stops[n] > 0:
            lab[n] = 1
        elif neg[n] > 0:
            lab[n] = 2
    stack = np.empty((M + 1, 2), dtype=np.int64)
    log_c = np.empty((M * K + 1, 2), dtype=np.int64)
    log_l = np.empty((M + 1, 2), dtype=np.int64)
    return C, lab, live, cnt, stp, ec, log_n, log_e, stack, log_c, log_l


@njit(cache=True, nogil=True)
def _edsm_blues(C, red, R, is_red, seen, it, blues, sinks, use_h, cnt, live):
    """Fill ``blues[:nb]`` with the blue states of round ``it``, ``(node, red parent, symbol)``
    (a child of a red state that is not red; with ``sinks``, only those that accepted traces
    reach in the merged automaton: ``cnt`` above 0 with ``use_h``, else ``live``), and return
    ``nb``."""
    nb = 0
    for i in range(R):
        r = red[i]
        for y in range(C.shape[1]):
            c = C[r, y]
            if (
                c >= 0
                and not is_red[c]
                and seen[c] != it
                and not (sinks and not (cnt[c] > 0 if use_h else live[c]))
            ):
                seen[c] = it
                blues[nb, 0] = c
                blues[nb, 1] = r
                blues[nb, 2] = y
                nb += 1
    return nb


@njit(cache=True, nogil=True)
def _edsm_delta(C, red, R):
    """``[R, K]``: the DFA of the red states ``red[:R]`` (-1: no transition, or one to a node that
    is not red)."""
    M = C.shape[0]
    index = np.full(M, -1, dtype=np.int64)
    for i in range(R):
        index[red[i]] = i
    delta = np.full((R, C.shape[1]), -1, dtype=np.int64)
    for i in range(R):
        for y in range(C.shape[1]):
            c = C[red[i], y]
            if c >= 0:
                delta[i, y] = index[c]
    return delta


@njit(cache=True, nogil=True)
def edsm(first_child, n_children, sym, stops, neg, K, count, log_term, choices, sinks, chi):
    """Blue-fringe evidence-driven state merging on a labelled prefix tree (:mod:`automata.edsm`).

    ``log_term < 0`` and ``chi`` empty: plain EDSM (:func:`_edsm_fold`). ``log_term >= 0``: ``edsm-hoeffding``
    (:func:`_edsm_fold_h`, ``log_term = sqrt(0.5 log(2 / eps))``): a merge is also refused when a
    pair the fold meets fails ALERGIA's Hoeffding test on the merged automaton's accepted-trace
    counts (``count[n]``: accepted traces through node ``n``), and the score adds, for every pair
    the test passed, the smaller of the two counts.

    ``chi`` (``[K + 1]``; empty for the other two): ``edsm-lr``, whose folds test the counts with
    the likelihood-ratio test at the thresholds ``chi`` instead of Hoeffding's (``log_term`` is not
    used) and whose score takes off the traces expected on the transitions one side lacks
    (:func:`_edsm_fold_h`). Scores are floats; a merge is consistent when its score is above
    ``-inf``. Its penalties are sums of fractions, so two merges whose scores are equal in exact
    arithmetic may differ in the last bit, and the rounding, not the scan's order, then breaks
    the tie (the reference in the tests adds them in the same order).

    ``choices`` (``[D]``, for :mod:`automata.edsm_search`): at merge decision ``t < D`` (rounds
    that end in a merge, not in a promotion, counted from 0), the merge made is the
    ``choices[t]``-th best consistent one (0: EDSM's own; candidates ranked by score, highest
    first, ties in the scan's order: blue states in prefix order, then red states in the order
    they turned red); an empty array is plain EDSM, at no extra cost. Choices beyond the run's
    last decision are not used.

    ``sinks``: a state no accepted trace reaches (in the merged automaton: ``cnt`` for
    ``edsm-hoeffding`` and ``edsm-lr``, ``live`` for plain EDSM, which the committed folds keep) is never a blue
    state; it stays out of the DFA, whose transition to it is -1 (:mod:`automata.edsm_search`).

    Returns ``(red, delta, valid, n_merges)``: the red node ids in the order they turned red (the
    root first), ``delta[i, x]``, the index in ``red`` of state ``i``'s ``x``-successor (-1 if
    none), ``valid``, False when a decision ``t`` had ``choices[t]`` or fewer candidates (the run
    stops there, and ``red`` and ``delta`` are not a result), and ``n_merges``, the run's merge
    decisions."""
    M = first_child.shape[0]
    use_h = log_term >= 0 or chi.shape[0] > 0
    C, lab, live, cnt, stp, ec, log_n, log_e, stack, log_c, log_l = _edsm_setup(
        first_child, n_children, sym, stops, neg, K, count, use_h
    )
    is_red = np.zeros(M, dtype=np.bool_)
    red = np.empty(M, dtype=np.int64)
    is_red[0] = True
    red[0] = 0
    R = 1
    seen = np.full(M, -1, dtype=np.int64)
    blues = np.empty((M, 3), dtype=np.int64)
    D = choices.shape[0]
    n_merges = 0
    valid = True
    cand = np.empty((M * 4 + 16 if D > 0 else 1, 4), dtype=np.int64)  # b, r, p, y
    cand_s = np.empty(cand.shape[0])  # their scores
    it = 0
    while True:
        it += 1
        nb = _edsm_blues(C, red, R, is_red, seen, it, blues, sinks, use_h, cnt, live)
        if nb == 0:
            break
        order = np.argsort(blues[:nb, 0])
        best = -np.inf
        best_b = -1
        best_r = -1
        best_p = -1
        best_x = -1
        promoted = False
        deviate = n_merges < D and choices[n_merges] > 0
        n_cand = 0
        for k in range(nb):
            b = blues[order[k], 0]
            p = blues[order[k], 1]
            y = blues[order[k], 2]
            b_best = -np.inf
            for i in range(R):
                if use_h:
                    s = _edsm_fold_h(
                        red[i],
                        b,
                        p,
                        y,
                        C,
                        lab,
                        stack,
                        log_c,
                        log_l,
                        False,
                        cnt,
                        stp,
                        ec,
                        log_n,
                        log_e,
                        log_term,
                        chi,
                    )
                else:
                    si = _edsm_fold(red[i], b, p, y, C, lab, K, stack, log_c, log_l, False, live)
                    s = float(si) if si >= 0 else -np.inf
                if s > b_best:
                    b_best = s
                if deviate and s > -np.inf:
                    if n_cand == cand.shape[0]:
                        grown = np.empty((2 * n_cand, 4), dtype=np.int64)
                        grown[:n_cand] = cand
                        cand = grown
                        grown_s = np.empty(2 * n_cand)
                        grown_s[:n_cand] = cand_s
                        cand_s = grown_s
                    cand_s[n_cand] = s
                    cand[n_cand, 0] = b
                    cand[n_cand, 1] = red[i]
                    cand[n_cand, 2] = p
                    cand[n_cand, 3] = y
                    n_cand += 1
                if s > best:
                    best = s
                    best_b = b
                    best_r = red[i]
                    best_p = p
                    best_x = y
            if b_best == -np.inf:
                is_red[b] = True
                red[R] = b
                R += 1
                promoted = True
                break
        if not promoted:
            if deviate:
                # the choices[n_merges]-th best merge (score descending, then the scan's order)
                rank = np.argsort(-cand_s[:n_cand], kind="mergesort")
                if choices[n_merges] >= n_cand:
                    valid = False
                    break
                j = rank[choices[n_merges]]
                best_b = cand[j, 0]
                best_r = cand[j, 1]
                best_p = cand[j, 2]
                best_x = cand[j, 3]
            n_merges += 1
            if use_h:
                _edsm_fold_h(
                    best_r,
                    best_b,
                    best_p,
                    best_x,
                    C,
                    lab,
                    stack,
                    log_c,
                    log_l,
                    True,
                    cnt,
                    stp,
                    ec,
                    log_n,
                    log_e,
                    log_term,
                    chi,
                )
            else:
                _edsm_fold(best_r, best_b, best_p, best_x, C, lab, K, stack, log_c, log_l, True, live)
    return red[:R].copy(), _edsm_delta(C, red, R), valid, n_merges
