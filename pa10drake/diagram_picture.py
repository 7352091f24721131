"""The wiring picture of a diagram, from Drake's graphviz output."""

import shutil
import subprocess
from pathlib import Path

from pa10drake.station import MakeRmrcDiagram


def RenderDiagram(scenario, filename, *, max_depth=1) -> Path:
    """Writes the wiring of ``MakeRmrcDiagram(scenario)`` to ``filename``:
    ``.dot`` as is, ``.svg``/``.png`` through graphviz's ``dot``."""
    out = Path(filename)
    fmt = out.suffix.lstrip(".").lower()
    if fmt not in ("dot", "svg", "png"):
        raise ValueError(f"diagram: --out must end in .svg, .png or .dot, "
                         f"got {out.name}")
    dot_source = MakeRmrcDiagram(scenario).GetGraphvizString(
        max_depth=max_depth)
    if fmt == "dot":
        out.write_text(dot_source)
        return out
    dot = shutil.which("dot")
    if dot is None:
        raise ValueError("diagram: graphviz's `dot` is not installed (e.g. "
                         "`apt-get install graphviz`); --out F.dot needs "
                         "nothing")
    subprocess.run([dot, f"-T{fmt}", "-o", str(out)], input=dot_source,
                   text=True, check=True)
    return out
