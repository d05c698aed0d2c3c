"""Cooking: reference constraints. HAND-WRITTEN by the coast-z3 authors, not written by a VLM.

The domain is blind to five physical facts of the kitchen; these rules say them:
(1) a lid on a pot is in the way of the hand: nothing is taken out of or put into a covered
    pot (the lid itself excepted: it is what comes off);
(2) each arm reaches only its own side and the middle plate: the left arm never works at the
    right plate, pot or table patch, and the right arm never at the left ones;
(3) lids do not stack (the knob is in the way) and (5) lifting a lid drops what lies on it:
    nothing is put on a lid;
(4) a lid covers a whole plate (or a table patch): nothing is put on a surface a lid lies on,
    and a lid is put only on a plate or a patch of table that is empty.
"""
VERSION = 1

SIDES = {"left": ("plate-left", "pot-left", "table-left"),
         "right": ("plate-right", "pot-right", "table-right")}


def constraints(c):
    other_lid_on = c.exists("?l", c.fact("lid", "?l") & c.fact("on", "?l", "?s")
                            & c.not_(c.equal("?l", "?o")))
    c.forbid(c.action("pick", o="?o", s="?s"), when=c.fact("pot", "?s") & other_lid_on,
             reason="a lid on the pot is in the way of the hand", id="pick-covered-pot")
    c.forbid(c.action("place", o="?o", s="?s"), when=other_lid_on,
             reason="a lid lies on it: the pot is covered, the plate or table patch taken",
             id="place-under-lid")
    c.forbid(c.action("place", s="?s"), when=c.fact("lid", "?s"),
             reason="lids do not stack (the knob), and what lies on a lid falls when it is "
                    "lifted", id="place-on-lid")
    c.forbid(c.action("place", o="?o", s="?s"),
             when=c.fact("lid", "?o") & c.any_of(c.fact("plate", "?s"), c.fact("table", "?s"))
             & c.exists("?x", c.fact("on", "?x", "?s")),
             reason="a lid covers the whole plate: what lies there is in its way",
             id="lid-on-taken-plate")
    for arm, side in SIDES.items():
        other = "right" if arm == "left" else "left"
        for surface in side:
            for action in ("pick", "place"):
                c.forbid(c.action(action, a=other, s=surface),
                         reason=f"{surface} is out of the {other} arm's reach",
                         id=f"{action}-{other}-{surface}")
