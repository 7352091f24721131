"""Lines typed in the terminal running `pa10drake sim|hw`: one reader for
the commands every capability adds (the force loop's ``reset``, teaching's
Enter and ``undo``)."""

import queue
import sys
import threading


class TerminalCommands:
    """Reads stdin on a thread of its own while a run goes on; ``check(t)``
    (the run's loop, between steps) calls the action of each line typed:
    ``commands`` maps a line (stripped; "" is a bare Enter) to
    (what it does, in words; action(t)). One line says them at the start,
    and an unknown line says them again."""

    def __init__(self, commands: dict):
        self._commands = dict(commands)
        self._lines = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()
        print(self.help(), flush=True)

    def help(self) -> str:
        return "type here: " + "; ".join(
            f"{'Enter' if line == '' else f'`{line}` and Enter'} {words}"
            for line, (words, _) in self._commands.items())

    def _read(self):
        try:
            for line in sys.stdin:
                self._lines.put(line.strip())
        except (OSError, ValueError):  # no stdin to read (closed, captured)
            return

    def check(self, t):
        while not self._lines.empty():
            line = self._lines.get()
            if line in self._commands:
                self._commands[line][1](t)
            elif line:
                print(f"unknown command {line!r}; {self.help()}", flush=True)
