"""Spinners for the stages without steps: drawn on a terminal, nothing elsewhere, gone after."""

from __future__ import annotations

import io
import time

from rich.console import Console

from staticmap.progress import working


def test_a_spinner_is_drawn_on_a_terminal_and_left_nowhere_else():
    screen = io.StringIO()
    terminal = Console(file=screen, force_terminal=True, width=80)
    with working("scoring the map by the labels", console=terminal):
        time.sleep(0.3)
    assert "scoring the map by the labels" in screen.getvalue()
    piped = io.StringIO()
    with working("scoring", console=Console(file=piped, force_terminal=False)):
        pass
    with working("scoring", enabled=False):
        pass
    assert piped.getvalue() == ""
