"""pitsim: vehicle dynamics of the Precision Immobilization Technique (PIT).

Implements Zhou, Lu & Peng, "Vehicle dynamics in response to the maneuver of
precision immobilization technique": the pursuer's ramp steering on a bicycle
model (Eqs. 1-2), the 4-DOF vehicle model (Eqs. 3-6), the light-impact collision
model (Eqs. 7-14) and the post-impact motion with successive contacts.

The public API is what ``__all__`` lists (the README and the API reference show it). Its
names are declared in ``__init__.pyi`` and imported on first use (lazy_loader, Scientific
Python's SPEC 1): ``import pitsim`` itself imports nothing heavy, so that the ``pitsim``
command handles a Ctrl-C from its very start (pitsim.__main__).
"""

import lazy_loader as _lazy

_attribute, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)


def __getattr__(name: str):
    if name == "__version__":
        from importlib import metadata

        try:
            return metadata.version("pitsim")
        except metadata.PackageNotFoundError:  # a source tree that was not installed
            return "0+unknown"
    return _attribute(name)
