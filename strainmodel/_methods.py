"""How a strain is computed: the methods a caller may ask for, and those the solver picks."""

from __future__ import annotations

from enum import StrEnum

from ._errors import ParameterError

__all__ = ["Method"]


class Method(StrEnum):
    """How a strain was (or is to be) computed.

    Examples
    --------
    >>> import strainmodel as sm
    >>> sm.Method.parse("exact"), sm.Method("closed_form") is sm.Method.CLOSED_FORM
    (<Method.EXACT: 'exact'>, True)
    """

    AUTO = "auto"  #: choose per position: none, closed form, or exact on just-fine-enough profiles
    NONE = "none"  #: nothing in reach: zero strain, no work
    CLOSED_FORM = "closed_form"  #: the SI's geometric models (and the spherical cap), exact
    EXACT = "exact"  #: shortest path in the corridor between polylines, exact for polylines
    SI_MODEL = "si_model"  #: the SI's mathematical model (eq. 5, 8, 11) as written
    GRID = "grid"  #: baseline: heights on a grid, length minimised with scipy
    ENERGY = "energy"  #: the elastic level: the membrane's energy minimised (not a choice)

    @classmethod
    def parse(cls, value) -> Method:
        """``value`` as a method a caller may ask for, else a ParameterError.

        Parameters
        ----------
        value : str or Method
            A member or its value, not ``none`` nor ``energy`` (the solver's own).

        Returns
        -------
        Method
        """
        try:
            m = cls(value)
        except ValueError as err:
            names = ", ".join(m.value for m in cls if m not in (cls.NONE, cls.ENERGY))
            raise ParameterError(f"method={value!r} is not one of: {names}") from err
        if m in (cls.NONE, cls.ENERGY):
            raise ParameterError(f"method={value!r} is chosen by the solver, not by the caller")
        return m
