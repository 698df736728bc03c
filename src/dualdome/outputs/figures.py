"""The study pages' figures: a matplotlib figure as PNG bytes, and a PNG as a self-contained
``<img>`` (every page of a study stands alone, with no file beside it)."""

from __future__ import annotations

import base64
import io


def figure_png(fig) -> bytes:
    """``fig`` drawn as PNG (100 dpi), then closed."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()


def img_tag(png: bytes) -> str:
    """An <img> with the PNG bytes ``png`` embedded, so the page stands alone."""
    return f'<img src="data:image/png;base64,{base64.b64encode(png).decode("ascii")}">'
