"""The independent swelling reference moved to closed_forms.py (kept so that branches written
against this name still import; new tests use closed_forms). Not collected by pytest."""

from closed_forms import SALTS, R, species, stress, swelling  # noqa: F401
from closed_forms import salt_donnan as donnan  # noqa: F401
from closed_forms import salt_pressure as pressure  # noqa: F401
