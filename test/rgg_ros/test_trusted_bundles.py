import pytest

from rgg_ros.bundle import BundleError, bundle_hash
from rgg_ros.trusted_bundles import check_trusted, parse_trusted


def test_a_list_of_hashes_is_parsed_and_anything_else_named():
    a, b = "a" * 64, "0123456789abcdef" * 4
    assert parse_trusted("") is None and parse_trusted("  ") is None
    assert parse_trusted(f"{a}, {b.upper()}\n") == {a, b}
    with pytest.raises(ValueError, match="'abc' is not a sha256 content hash"):
        parse_trusted(f"{a},abc")


def test_only_a_listed_bundle_passes(tiny_bundle):
    digest = bundle_hash(tiny_bundle)
    check_trusted("bundle", tiny_bundle, parse_trusted(digest))
    check_trusted("bundle", tiny_bundle, None)            # no list: anything intact
    with pytest.raises(BundleError, match=f"content_sha256 {digest}\\) is not in trusted_bundles"):
        check_trusted("bundle", tiny_bundle, parse_trusted("f" * 64))
