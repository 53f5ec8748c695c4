"""Contacts: the linear spring-dashpot law (thesis sec 3.1) and the search for touching pairs.

``spring_dashpot`` holds the law and the contact forces of a pair list; ``cell_list`` builds
the candidate pairs from particles sorted by cell; ``neighbors`` keeps them (or all pairs for
small N), decides when to rebuild and detects overflow. The names below load on first use.
"""

from granjax._lazy import lazy_attributes

_NAMES = {
    "ContactResult": "granjax.contact.spring_dashpot",
    "SpringDashpot": "granjax.contact.spring_dashpot",
    "contact_forces": "granjax.contact.spring_dashpot",
    "damping_ratio": "granjax.contact.spring_dashpot",
    "touching": "granjax.contact.spring_dashpot",
    "ContactList": "granjax.contact.neighbors",
    "ContactSearch": "granjax.contact.neighbors",
    "CandidateList": "granjax.contact.cell_list",
    "CellGrid": "granjax.contact.cell_list",
}
_SUBMODULES = {"cell_list", "neighbors", "spring_dashpot"}

__all__ = sorted(_NAMES)

__getattr__, __dir__ = lazy_attributes(__name__, _NAMES, _SUBMODULES)
