"""Shelf: reference constraints. HAND-WRITTEN by the coast-z3 authors, not written by a VLM.

The hand reaches a tile only straight in from the shelf's open side, over the tiles in front
of it (row 0 is the front): a block standing on any of them is in the way, for picking from
the tile and for placing onto it. The domain does not know this; these two rules say it.
"""
VERSION = 1


def constraints(c):
    corridor_blocked = c.exists("?o ?f", c.fact("infront", "?f", "?r") & c.fact("on", "?o", "?f"))
    c.forbid(c.action("pick", r="?r"), when=corridor_blocked,
             reason="a block in front of the tile is in the way of the hand", id="pick-corridor")
    c.forbid(c.action("place", r="?r"), when=corridor_blocked,
             reason="a block in front of the tile is in the way of the hand", id="place-corridor")
