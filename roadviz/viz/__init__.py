"""The visual edges: a Rerun recording (:mod:`.recording`) and a viser viewer (:mod:`.viewer`).

Nothing here is imported by ``import roadviz``; each module imports its library itself.
"""
