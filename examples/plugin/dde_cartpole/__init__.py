"""dde-cartpole: an example dde plugin adding the ``cart_pole`` model.

dde finds the model through the ``dde.models`` entry point declared in this
package's ``pyproject.toml`` (``cart_pole = "dde_cartpole.model:ENTRY"``); nothing
in dde itself names it. See :mod:`dde_cartpole.model`.
"""

__version__ = "0.1.0"
