"""One registry for every kind of thing: names to one instance each, refused names said."""

import pytest

import strainmodel as sm


class Round:
    name = "round"


def test_a_name_holds_one_thing_and_an_unknown_one_is_refused_by_field():
    reg = sm.Registry("widget", "part.widget", KeyError)
    assert reg.register(Round) is Round and type(reg.of("round")) is Round
    reg.register(Round)  # the same class again (a module reloaded): its instance anew
    with pytest.raises(KeyError, match=r"part.widget='square' must be one of round"):
        reg.of("square")
    with pytest.raises(KeyError, match=r"must be one of round"):
        reg.of(["round"])  # (not a name: refused, not a TypeError)

    class Other:  # another class of that name
        name = "round"

    with pytest.raises(TypeError, match=r"a widget called 'round' is registered already"):
        reg.register(Other)
    with pytest.raises(TypeError, match=r"must set a name to be registered as a widget"):
        reg.register(type("Nameless", (), {}))


def test_instances_register_by_their_key_and_a_second_one_of_a_name_is_refused():
    """(Plate shapes are instances of one class, registered by their table: a second
    'hex' must not replace the first silently.)"""

    class Kind:
        def __init__(self, table):
            self.table = table

    reg = sm.Registry("kind of shape", "a plate's table", KeyError, key="table")
    hex_ = Kind("hex")
    assert reg.register(hex_) is hex_ and reg.register(hex_) is hex_  # itself again: kept
    with pytest.raises(TypeError, match=r"called 'hex' is registered already"):
        reg.register(Kind("hex"))
    assert reg.of("hex") is hex_
