"""Contacts: the linear spring-dashpot law (thesis sec 3.1) and the search for touching pairs.

``spring_dashpot`` holds the law and the contact forces of a pair list; ``neighbors`` finds the
candidate pairs with jax-md cell lists (or all pairs for small N) and detects overflow. The
names below load on first use.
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
}
_SUBMODULES = {"neighbors", "spring_dashpot"}

__all__ = sorted(_NAMES)

__getattr__, __dir__ = lazy_attributes(__name__, _NAMES, _SUBMODULES)
