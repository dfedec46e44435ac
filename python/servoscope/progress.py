"""Progress of long calls: a tqdm bar where tqdm is installed, else nothing, or the
caller's own callback."""

from __future__ import annotations

import contextlib

try:
    from tqdm.auto import tqdm
except ImportError:  # tqdm is optional
    tqdm = None


@contextlib.contextmanager
def _progress(progress, make_bar, update):
    """Yields `progress` when it is callable, None when it is false or tqdm is missing,
    else a callback that passes its argument to `update(bar, value)` on `make_bar()`."""
    if callable(progress) or not progress or tqdm is None:
        yield progress if callable(progress) else None
        return
    bar = make_bar()
    try:
        yield lambda value: update(bar, value)
    finally:
        bar.close()


def fraction_progress(progress, label: str):
    """The callback a simulation gets (the fraction done): `progress` itself when it is
    callable, a tqdm bar in percent when it is true and tqdm is there."""
    return _progress(
        progress,
        lambda: tqdm(total=100, desc=label, unit="%", leave=False),
        lambda bar, fraction: bar.update(round(100 * fraction) - bar.n),
    )


def status_progress(progress, label: str):
    """The callback a fit or diagnosis gets (status lines): `progress` itself when it is
    callable, a tqdm status line when it is true and tqdm is there."""
    return _progress(
        progress,
        lambda: tqdm(desc=label, bar_format="{desc}: {elapsed} {postfix}", leave=False),
        lambda bar, line: bar.set_postfix_str(line),
    )
