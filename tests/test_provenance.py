"""Provenance: a dataset's code permalink is a URL or absent, never a sentence."""

import pytest

from toolkit import provenance
from toolkit.dataset.metadata import credits

SHA = "34227fcf4a9b1ea5cbf296561a495bb41f95bd73"


@pytest.mark.parametrize("remote, url", [
    ("https://github.com/lab/autosearch.git", f"https://github.com/lab/autosearch/tree/{SHA}"),
    ("git@github.com:lab/autosearch.git", f"https://github.com/lab/autosearch/tree/{SHA}"),
    ("ssh://git@gitlab.example.org/group/sub/autosearch", f"https://gitlab.example.org/group/sub/autosearch/tree/{SHA}"),
    ("https://user:token@github.com/lab/autosearch/", f"https://github.com/lab/autosearch/tree/{SHA}"),  # no secret
    ("/srv/git/autosearch.git", None),  # a local remote has no URL to share
    (None, None),
])
def test_code_permalink_from_the_origin_remote(monkeypatch, remote, url):
    monkeypatch.setattr(provenance, "_git", lambda *args: remote if args[:2] == ("remote", "get-url") else None)
    assert provenance.code_permalink(SHA) == url
    assert provenance.code_permalink(SHA + "-dirty") is None  # the code that ran is at no URL


def test_credits_default_to_gits_user_and_leave_out_a_missing_permalink(monkeypatch):
    config = {("config", "user.name"): "Ada Lovelace", ("config", "user.email"): "ada@example.org",
              ("remote", "get-url", "origin"): "git@github.com:lab/autosearch.git"}
    monkeypatch.setattr(provenance, "_git", lambda *args: config.get(args))
    assert credits((), SHA) == {"author": ["Ada Lovelace"], "author_email": ["ada@example.org"],
                                "code_permalink": f"https://github.com/lab/autosearch/tree/{SHA}"}
    assert credits(("Grace Hopper",), SHA + "-dirty") == {"author": ["Grace Hopper"], "author_email": []}
