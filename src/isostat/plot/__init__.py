"""Pictures: networks, packings, rigidity data and every command's result (the only
library code that imports matplotlib).

Names are loaded on first use, and matplotlib only when something is drawn.
"""

import lazy_loader as _lazy

#: Public names, by the module that defines them.
_API = {
    "network": ["draw_network"],
    "packing": ["plot_contact_network", "plot_forces_chains_clusters", "plot_isotropic_packing"],
    "results": ["plot_susceptibility", "plot_distribution", "plot_ladder_profile", "plot_ladder",
                "plot_percolation", "plot_instability"],
    "rigidity": ["plot_backbone"],
}

__getattr__, __dir__, __all__ = _lazy.attach(__name__, submodules=set(_API), submod_attrs=_API)
