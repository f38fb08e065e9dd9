"""The README's scene example is a valid scene (what `gelfem check` says of it)."""

import re

from conftest import ROOT, run_cli


def test_readme_toml_example_passes_check(tmp_path):
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```toml\n(.*?)```", text, flags=re.S)
    assert blocks, "no ```toml block in the README"
    for i, block in enumerate(blocks):
        f = tmp_path / f"example{i}.toml"
        f.write_text(block)
        p = run_cli(["check", f])
        assert p.returncode == 0, p.stderr
        assert "valid" in p.stdout
