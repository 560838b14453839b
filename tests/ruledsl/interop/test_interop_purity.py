"""The one-way dependency for the interop code: the framework knows nothing of wheel loaders.

The framework's interop modules may not import ``plants`` and may not name the domain in code,
strings or docstrings (comments may); the wheel-loader specifics live in ``plants/contract.py``
(the contract the plant ``fmu`` takes from the default plant) and ``plants/gym.py``.  Checked on the tokens of the source, so a word in a comment does not count.
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
FILES = sorted((ROOT / "ruledsl" / "interop").glob("*.py")) + [
    ROOT / "ruledsl" / name for name in ("gym.py", "plant/control.py", "cli/interop.py")
]
WORDS = re.compile(r"wheel|bucket|payload|fuel|lumped|planar|\bloader|gear|truck|\bpile", re.IGNORECASE)


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_no_plants_import_and_no_domain_words(path):
    text = path.read_text()
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Import):
            assert not any(a.name.split(".")[0] == "plants" for a in node.names), path
        elif isinstance(node, ast.ImportFrom):
            assert (node.module or "").split(".")[0] != "plants", path
    found = []
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type in (tokenize.NAME, tokenize.STRING) and WORDS.search(tok.string):
            found.append((tok.start[0], WORDS.search(tok.string).group(0)))
    assert found == [], f"{path.name}: {found}"


def test_the_word_list_catches_what_it_should():
    assert WORDS.search('"a wheel loader"') and WORDS.search("fuel_rate") and not WORDS.search("compiled config_loader")
