"""What every figure of the tools ends with: laid out, saved as PNG, closed."""
from __future__ import annotations

from pathlib import Path


def save_png(fig, path: Path, dpi: int = 110) -> Path:
    """Lay out ``fig``, save it as the PNG ``path`` at ``dpi``, close it; returns ``path``."""
    import matplotlib.pyplot as plt
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
