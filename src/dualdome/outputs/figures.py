"""The figures' PNG encoding: a matplotlib figure as PNG bytes (the run report's and the study pages'),
and a PNG as a self-contained ``<img>`` (every page stands alone, with no file beside it)."""

from __future__ import annotations

import base64
import io

# zlib level of the PNGs: 1 encodes a report's figures several times faster than PIL's default 6
# for files about 1.3x larger; the pixels are the same (PNG is lossless).
PNG_COMPRESS_LEVEL = 1


def figure_png(fig, dpi: float = 100) -> bytes:
    """``fig`` drawn as PNG at ``dpi`` (dots per inch), then closed.

    A figure laid out by ``tight_layout()`` keeps a placeholder layout engine, and ``savefig``
    draws a figure with any layout engine twice (once, rendering off, to lay it out): the layout
    is already fixed, so the engine is dropped first and the figure is drawn once.
    """
    import matplotlib
    import matplotlib.pyplot as plt
    from matplotlib.layout_engine import PlaceHolderLayoutEngine

    if isinstance(fig.get_layout_engine(), PlaceHolderLayoutEngine) and not (
            matplotlib.rcParams["figure.autolayout"] or matplotlib.rcParams["figure.constrained_layout.use"]):
        fig.set_layout_engine(None)              # with those rcParams off: no engine at all
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
    plt.close(fig)
    return buf.getvalue()


def img_tag(png: bytes) -> str:
    """An <img> with the PNG bytes ``png`` embedded, so the page stands alone."""
    return f'<img src="data:image/png;base64,{base64.b64encode(png).decode("ascii")}">'
