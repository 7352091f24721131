"""One log contract (pa10drake/log_contract.py): the diagram's exported
ports, the npz of `--log`, its help and docs/command.md name the same
signals."""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from pa10drake import log_contract
from pa10drake.scenario import LoadScenario
from pa10drake.station import BuildRmrcDiagram

ROOT = Path(__file__).resolve().parent.parent
# Every capability at once: the guard, the wrist sensor and a force task.
EVERYTHING = ROOT / "diagrams" / "press_and_slide.yaml"


def test_the_diagram_exports_each_signal_of_its_capabilities():
    tour = BuildRmrcDiagram(LoadScenario(text="{collision: null}"))
    names = [tour.diagram.get_output_port(i).get_name()
             for i in range(tour.diagram.num_output_ports())]
    assert names == [s.name for s in log_contract.SIGNALS
                     if s.capability == "rmrc"]
    press = BuildRmrcDiagram(LoadScenario(str(EVERYTHING)), log=True)
    names = [press.diagram.get_output_port(i).get_name()
             for i in range(press.diagram.num_output_ports())]
    assert names == list(log_contract.NAMES)
    assert list(press.loggers) == list(log_contract.NAMES)
    for signal in log_contract.SIGNALS:
        assert press.diagram.GetOutputPort(signal.name).size() == \
            signal.columns, signal.name


def test_the_npz_holds_the_contracts_arrays(tmp_path):
    log = tmp_path / "run.npz"
    subprocess.run(
        [sys.executable, "-m", "pa10drake.cli", "sim", str(EVERYTHING),
         "--no-meshcat", "--duration", "0.2", "--log", str(log)],
        check=True, capture_output=True, text=True)
    arrays = np.load(log)
    assert set(arrays.files) == set(log_contract.NAMES) | set(
        log_contract.EXTRA_ARRAYS)
    for signal in log_contract.SIGNALS:
        expected = (arrays["t"].size,) if signal.columns == 1 else (
            arrays["t"].size, signal.columns)
        assert arrays[signal.name].shape == expected, signal.name


def _names(text):
    return set(re.findall(r"\b[a-z][a-z_]*\b", text)) & (
        set(log_contract.NAMES) | set(log_contract.EXTRA_ARRAYS))


def test_the_help_and_the_docs_name_the_same_arrays():
    help_text = subprocess.run(
        [sys.executable, "-m", "pa10drake.cli", "sim", "--help"],
        check=True, capture_output=True, text=True).stdout
    log_help = help_text[help_text.index("\n  --log F.npz"):]
    log_help = log_help[:log_help.index("\n  --", 1)]
    everything = set(log_contract.NAMES) | set(log_contract.EXTRA_ARRAYS)
    assert _names(log_help) == everything
    docs = (ROOT / "docs" / "command.md").read_text()
    paragraph = docs[docs.index("`--log` writes the arrays"):]
    paragraph = paragraph[:paragraph.index("\n\n")]
    assert set(re.findall(r"`([a-z_]+)`", paragraph)) == everything
