"""Resource limits: a run, a road or a sweep is refused before it allocates more than this.

The figures are estimates of the large arrays a run holds at once (numpy's own, not Python's
overhead); a refused input names the field that sets the size and says how large it would be.
"""

from __future__ import annotations

MEMORY_BUDGET_BYTES = 4 << 30  # 4 GiB: a sixth of this 24 GiB machine, most of a small laptop's free memory


class MemoryBudgetError(ValueError):
    """An input would need more memory than ``MEMORY_BUDGET_BYTES``; the message names the field."""


def check_bytes(nbytes: float, what: str, hint: str) -> None:
    """Raise MemoryBudgetError when ``nbytes`` exceeds the budget: ``what`` names the fields, ``hint``
    says what to change."""
    if nbytes > MEMORY_BUDGET_BYTES:
        raise MemoryBudgetError(f"{what} would need {nbytes / 2 ** 30:.3g} GiB of memory, over the "
                                f"{MEMORY_BUDGET_BYTES / 2 ** 30:g} GiB budget; {hint}")
