"""Matplotlib without a display, one colour per algorithm, and how figures are written."""

COLORS = {'dexr': 'tab:red', 'derl': 'tab:green', 'exp': 'tab:blue', 'td3': 'tab:gray',
          'eipo': 'gold', 'sb3_td3': 'black'}   # the paper draws EIPO in yellow


def legend(ax, **kw):
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kw)


def pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, path, layout=True):
    """Lay out, write (110 dpi) and close a figure; its path. layout=False for figures whose
    colorbar tight_layout cannot place."""
    if layout:
        fig.tight_layout()
    fig.savefig(path, dpi=110)
    pyplot().close(fig)
    return path
