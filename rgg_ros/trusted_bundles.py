"""Load only the bundles a deployment chose: a list of content hashes (as pip's --require-hashes).

A bundle's content hash proves it intact, not who made it: whoever can write a bundle folder can
recompute the hash of a forged one. A deployment that names the hashes it trusts (the planner
node's ``trusted_bundles`` parameter, set at start-up only) gets every other bundle refused by name
before its weights are read: the Diffuser, and the gap predictor and value function beside it.
"""
from __future__ import annotations

import re

from rgg_ros.bundle import BundleError, bundle_hash

_HASH = re.compile(r"[0-9a-f]{64}")


def parse_trusted(text: str) -> frozenset[str] | None:
    """The sha256 hashes of ``text`` (separated by commas or white space); None for an empty text
    (no list: every intact bundle is loaded). ValueError naming an entry that is no sha256."""
    entries = [e for e in re.split(r"[\s,]+", text.strip().lower()) if e]
    if not entries:
        return None
    bad = [e for e in entries if not _HASH.fullmatch(e)]
    if bad:
        raise ValueError(f"trusted_bundles entry {bad[0][:80]!r} is not a sha256 content hash (64 hex digits: "
                         f"the content_sha256 in a bundle's config.json)")
    return frozenset(entries)


def check_trusted(what: str, name, trusted: frozenset[str] | None, digest: str | None = None) -> None:
    """Refuse (BundleError) bundle ``name`` (``what`` it is, for the message) unless its content
    hash (``digest``, read from its config when not given) is in ``trusted``; no list: no refusal."""
    if trusted is None:
        return
    digest = digest or bundle_hash(name)
    if digest not in trusted:
        raise BundleError(f"{what} {name} (content_sha256 {digest}) is not in trusted_bundles: only the "
                          f"{len(trusted)} bundle(s) listed there are loaded")
