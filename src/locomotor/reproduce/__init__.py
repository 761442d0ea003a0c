"""Reproduction reports: each paper's headline figures as data, measured and judged.

A paper's *claims* (:mod:`locomotor.reproduce.claims`) are rows of a table shipped as package
data: what the paper reports, where, which run of which experiment measures it and the rule
of agreement (:mod:`locomotor.reproduce.rules`). ``locomotor reproduce PAPER`` runs what the
rows need (:mod:`locomotor.reproduce.runs`), judges every row and writes a static web report
(:mod:`locomotor.reproduce.pages`) and the README's table (:mod:`locomotor.reproduce.markdown`).
"""
