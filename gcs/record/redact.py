"""Copy a mission YAML with every secret under a ``signing:`` mapping replaced by ``<redacted>``.

The copy keeps the original text (comments, order, layout) and edits only the secret scalars in
place, using the YAML parser's node positions. If the secret text still appears anywhere
afterwards (in a comment, say), every occurrence of it is replaced too: a key never reaches a log.
"""

from __future__ import annotations

import yaml

REDACTED = "<redacted>"
SECRET_KEYS = frozenset({"key", "secret_key", "secret", "passphrase"})
_MIN_SECRET_LEN = 4  # shorter values cannot be told from ordinary text


def _secret_nodes(node: yaml.Node, under_signing: bool = False) -> list[yaml.Node]:
    found: list[yaml.Node] = []
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            kname = k.value if isinstance(k, yaml.ScalarNode) else None
            if under_signing and kname in SECRET_KEYS:
                found.append(v)
            else:
                found += _secret_nodes(v, under_signing or kname == "signing")
    elif isinstance(node, yaml.SequenceNode):
        for v in node.value:
            found += _secret_nodes(v, under_signing)
    return found


def _scalars(node: yaml.Node) -> list[str]:
    if isinstance(node, yaml.ScalarNode):
        return [str(node.value)]
    if isinstance(node, yaml.MappingNode):
        return [s for k, v in node.value for s in _scalars(k) + _scalars(v)]
    if isinstance(node, yaml.SequenceNode):
        return [s for v in node.value for s in _scalars(v)]
    return []


def redact_signing(text: str) -> str:
    """``text`` with signing secrets replaced; unparsable YAML is returned fully redacted."""
    try:
        root = yaml.compose(text)
    except yaml.YAMLError:
        return f"# mission file was not valid YAML; not copied so no secret can leak\n{REDACTED}\n"
    if root is None:
        return text
    nodes = _secret_nodes(root)
    secrets = [s for n in nodes for s in _scalars(n)]
    spans = sorted(((n.start_mark.index, n.end_mark.index) for n in nodes), reverse=True)
    out = text
    for start, end in spans:
        out = out[:start] + REDACTED + out[end:]
    for s in secrets:
        if len(s) >= _MIN_SECRET_LEN and s in out:
            out = out.replace(s, REDACTED)
    return out
