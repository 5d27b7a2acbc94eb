"""The protocols, written once: the preset, the methods and each method's seed count.

`socialdrive reproduce --protocol NAME` takes the preset, the methods and the seeds from here
(docs/studies/preregistered.md and docs/runs.md, "Protocols");
`--seeds-for METHOD=N` overrides one method's count. SB3's DQN check is a method of its own
(`sb3_check.METHOD`, a check: `trainer.Trainer.check`), counted here like the others.

DQN-YI with the residual feature (the pre-registration's "DQN-YI with RES") is the method
`DQN-YI+RES` (`agents/methods.py` EXTENSIONS; its packaged paper+res model is fitted on the
`interactive` preset's recordings).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from socialdrive.runs.sb3_check import METHOD as SB3_METHOD
from socialdrive.runs.trainers import is_check, trainer_of


@dataclass(frozen=True)
class Protocol:
    name: str
    preset: str
    #: method -> training seeds 0..n-1, in the table's order (the checks, when in, last)
    seeds: Mapping[str, int]
    #: its hypotheses, endpoints, seeds and analysis were committed before any of its runs
    #: (docs/studies/preregistered.md): `compare` labels its tests pre-registered
    preregistered: bool = False
    #: the DQN family's update its runs must use (`ReproduceSettings.update`), or None: the
    #: default (a follow-up compared with an arm of record takes that arm's trainer)
    update: str | None = None

    def __post_init__(self) -> None:
        for method in self.seeds:
            trainer_of(method)

    @property
    def methods(self) -> tuple[str, ...]:
        """Our methods (the checks excluded), in order."""
        return tuple(m for m in self.seeds if not is_check(m))

    @property
    def checks(self) -> tuple[str, ...]:
        """The checks on our methods it runs (SB3's DQN), in order."""
        return tuple(m for m in self.seeds if is_check(m))


PROTOCOLS: Mapping[str, Protocol] = MappingProxyType({p.name: p for p in (
    Protocol("interactive", "interactive", MappingProxyType({
        "DQN": 20, "DQN-YI": 20, "DQN-oracle": 20, "DQN-history": 10, "DQN-YI+RES": 10,
        "Double DQN": 5, "Dueling DQN": 5, "D3QN": 5, "A2C": 5, SB3_METHOD: 3}), preregistered=True),
    Protocol("dense", "dense", MappingProxyType({"DQN": 10, "DQN-YI": 10, "DQN-oracle": 10}),
             preregistered=True),
    # US-101's merge (docs/studies/us101.md): the intention inputs aligned with the rows, the
    # paper's network and the belief filter side by side; the batched trainer
    Protocol("us101", "us101", MappingProxyType({
        "DQN": 20, "DQN-YI-aligned": 20, "DQN-YI-belief-aligned": 20, "DQN-oracle-aligned": 20,
        "Double DQN": 10, "D3QN": 10, "A2C": 3, SB3_METHOD: 3}), preregistered=True),
    # the dense follow-up (docs/studies/us101.md): the oracle aligned with the rows, against
    # the dense protocol's DQN arm (results/dense/), with that arm's trainer (torch)
    Protocol("dense-aligned", "dense", MappingProxyType({"DQN-oracle-aligned": 10}),
             preregistered=True, update="torch"),
)})


def recorded_preregistered(protocol: Mapping[str, object] | None, where: str) -> bool:
    """Whether runs recorded as `protocol` (a protocol.json's content: its "protocol" and
    "preset" keys, or None) are those of a pre-registered protocol: one of `PROTOCOLS` marked
    so, on that protocol's preset. ValueError naming `where` (the file) for a protocol not
    known or on another preset."""
    name = (protocol or {}).get("protocol")
    if name is None:
        return False
    known = PROTOCOLS.get(str(name))
    if known is None:
        raise ValueError(f"{where}: protocol {name!r} is not a known protocol "
                         f"({', '.join(PROTOCOLS)}); cannot tell whether it was pre-registered")
    preset = (protocol or {}).get("preset", known.preset)
    if preset != known.preset:
        raise ValueError(f"{where}: protocol {name!r} on preset {preset!r}, but that "
                         f"protocol is on {known.preset!r}")
    return known.preregistered


def get_protocol(name: str) -> Protocol:
    if name not in PROTOCOLS:
        raise ValueError(f"unknown protocol {name!r} (--protocol); known: {', '.join(PROTOCOLS)}")
    return PROTOCOLS[name]


def parse_seeds_for(items: list[str] | tuple[str, ...]) -> dict[str, int]:
    """`--seeds-for METHOD=N` (repeatable) -> {method: N}; ValueError naming the item."""
    out: dict[str, int] = {}
    for item in items:
        method, sep, n = item.rpartition("=")
        method = method.strip()
        if not sep or not method:
            raise ValueError(f"--seeds-for {item!r}: want METHOD=N, e.g. 'DQN-YI=10'")
        try:
            count = int(n)
        except ValueError:
            raise ValueError(f"--seeds-for {item!r}: N must be a whole number >= 1") from None
        if count < 1:
            raise ValueError(f"--seeds-for {item!r}: N must be >= 1")
        if method in out:
            raise ValueError(f"--seeds-for {method!r} given twice")
        out[method] = count
    return out


def parse_seed_range(text: str) -> tuple[int, int]:
    """`--only-seeds A-B` (or `A`) -> (A, B), inclusive; ValueError naming the option."""
    a, sep, b = text.partition("-")
    try:
        lo, hi = int(a), int(b) if sep else int(a)
    except ValueError:
        raise ValueError(f"--only-seeds {text!r}: want A-B (seeds A to B, inclusive), "
                         f"e.g. 0-4") from None
    if lo < 0 or hi < lo:
        raise ValueError(f"--only-seeds {text!r}: want 0 <= A <= B")
    return lo, hi


def seed_major(seeds: Mapping[str, int]) -> list[tuple[str, int]]:
    """Every (method, seed) of `seeds` ordered seed first: seed 0 of every method (in order),
    then seed 1, ...: a protocol stopped after any number of runs is balanced across methods."""
    top = max(seeds.values(), default=0)
    return [(m, k) for k in range(top) for m, n in seeds.items() if k < n]
