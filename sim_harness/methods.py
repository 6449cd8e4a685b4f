"""The methods a policy name stands for, declared once: who acts (a scripted rule on the
simulator, or a served network), where a learned one's contacts come from, and which
trained network answers it.

``heuristic`` and ``oracle`` read the simulator (no server); ``random-pair`` picks two
random points of the observed cloud with random orientations (the chance level); ``ours`` asks ``/map`` for
contacts (semantic correspondence) and ``/propose`` to orient and rank them; ``dualafford``
and ``m-where2act`` call ``/propose`` alone, so contacts come from the affordance heads of
the collaborative (``base``) or the M-Where2Act (``m2a``) network.
"""

from __future__ import annotations

from dataclasses import dataclass

CONTACT_SOURCES = ("mapped", "affordance")  # /map's correspondence, or the networks' affordance heads
FEASIBLE_CANDIDATES = 16  # ranked pairs a feasible-only learned policy checks, best first (client.feasibility)


@dataclass(frozen=True)
class Method:
    name: str
    contacts: str | None  # a learned method's contact source (CONTACT_SOURCES); None: scripted
    network: str = "none"  # the trained network that answers it: "base" (collaborative) | "m2a"; "none": scripted
    variant: str = "none"  # `biadapt train --variant` of that network ("none": scripted)
    observes: bool = False  # a scripted policy that acts on the rendered observation, not the simulator

    @property
    def scripted(self) -> bool:
        return self.contacts is None


HEURISTIC = Method("heuristic", None)
ORACLE = Method("oracle", None)
RANDOM_PAIR = Method("random-pair", None, observes=True)
OURS = Method("ours", "mapped", "base", "dualafford")
DUALAFFORD = Method("dualafford", "affordance", "base", "dualafford")
M_WHERE2ACT = Method("m-where2act", "affordance", "m2a", "m-where2act")

METHODS: dict[str, Method] = {m.name: m for m in (HEURISTIC, ORACLE, RANDOM_PAIR, OURS, DUALAFFORD, M_WHERE2ACT)}
SCRIPTED_POLICIES: tuple[str, ...] = tuple(name for name, m in METHODS.items() if m.scripted)
LEARNED_POLICIES: tuple[str, ...] = tuple(name for name, m in METHODS.items() if not m.scripted)


def get_method(name: str) -> Method:
    try:
        return METHODS[name]
    except KeyError:
        raise ValueError(f"unknown policy {name!r}; expected one of {', '.join(METHODS)}") from None


def method_for_contacts(contacts: str) -> Method:
    """The learned method that takes its contacts from ``contacts`` on the collaborative network."""
    if contacts not in CONTACT_SOURCES:
        raise ValueError(f"contacts must be one of {', '.join(CONTACT_SOURCES)}, got {contacts!r}")
    return OURS if contacts == OURS.contacts else DUALAFFORD
