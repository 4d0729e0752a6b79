"""Traces, the PDFA type, and passive learners (native ALERGIA and MDI; aalpy's ALERGIA).

Entry points: :func:`learn_pdfa` (one per algorithm through :class:`Algo`,
``eps="auto"`` for model selection, ``rejected=`` for ``edsm``, ``edsm-hoeffding``, ``edsm-search``, ``dfasat`` and
``alergia-negative``, which learn from accepted and rejected traces), :func:`select_eps` (the held-out curve),
:class:`SmoothedPDFA` / :func:`smoothed_log_prob` (smoothing for scoring),
:class:`PDFA`, :class:`DFA` and :func:`load_spec` (hand-written specifications),
:func:`build_fpta` (the prefix tree), :func:`read_traces` / :func:`read_labelled_traces` /
:func:`iter_traces` / :func:`write_traces`, and :func:`learn_io_mdp` (IOAlergia: a labeled MDP
from action/output traces, :class:`IOMDP`).
"""

from automata.dfa import DFA, load_spec
from automata.dfasat import SatConfig
from automata.edsm_search import SearchConfig
from automata.fpta import FPTA, build_fpta
from automata.ioalergia import IOMDP, IOTraceError, learn_io_mdp
from automata.learn import Algo, default_eps, learn_fpta, learn_pdfa, mc_to_pdfa
from automata.merging import TooManyStates
from automata.pdfa import PDFA, PDFAError, canonical, collapse_repeats, isomorphic, pdfa_from_table
from automata.select import Selection, select_eps
from automata.smoothing import SmoothedPDFA, Smoothing, SmoothingKind, smoothed_log_prob
from automata.traces import (
    TraceFileError,
    TraceFormat,
    guess_format,
    iter_labelled_traces,
    iter_traces,
    read_labelled_traces,
    read_traces,
    trace_lines,
    write_traces,
)

__all__ = [
    "DFA",
    "FPTA",
    "IOMDP",
    "PDFA",
    "Algo",
    "IOTraceError",
    "PDFAError",
    "SatConfig",
    "SearchConfig",
    "Selection",
    "SmoothedPDFA",
    "Smoothing",
    "SmoothingKind",
    "TooManyStates",
    "TraceFileError",
    "TraceFormat",
    "build_fpta",
    "canonical",
    "collapse_repeats",
    "default_eps",
    "guess_format",
    "isomorphic",
    "iter_labelled_traces",
    "iter_traces",
    "learn_fpta",
    "learn_io_mdp",
    "learn_pdfa",
    "load_spec",
    "mc_to_pdfa",
    "pdfa_from_table",
    "read_labelled_traces",
    "read_traces",
    "select_eps",
    "smoothed_log_prob",
    "trace_lines",
    "write_traces",
]
