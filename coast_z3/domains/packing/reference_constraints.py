"""Packing: reference constraints. HAND-WRITTEN by the coast-z3 authors, not written by a VLM.

The box's floor is one row that holds three blocks, and a slab takes all of it (and holds a
row of three); a block's top holds one block; under the lid a column holds at most two
blocks, never two big ones, and on a slab only small ones stack.
The domain does not know this (it is blind to volume); these rules say it.
"""
VERSION = 1


def constraints(c):
    has_slab = c.exists("?s", c.fact("slab", "?s"))
    # the floor: a slab covers it, so with a slab it holds the slab alone; else three blocks
    c.forbid(c.action("place-floor", o="?o"), when=~c.fact("slab", "?o") & has_slab,
             reason="a slab covers the whole floor: it goes there, the rest on top",
             id="slab-covers-floor")
    c.forbid(c.action("stack", o="?o"), when=c.fact("slab", "?o"),
             reason="a slab fits only on the floor", id="slab-on-floor")
    c.at_most(3, "?o", c.fact("onfloor", "?o"),
              reason="the floor is one row of three blocks", id="floor-row")
    c.at_most(3, "?o", c.fact("on", "?o", "?s") & c.fact("slab", "?s"),
              reason="a slab holds one row of three blocks", id="slab-row")
    c.at_most(1, "?o", c.fact("on", "?o", "?u") & c.fact("block", "?u"),
              reason="a block's top holds one block", id="one-on-a-block")
    # stack height: at most two blocks in a column, never two big ones, on a slab small only
    c.forbid(c.action("stack", u="?u"),
             when=c.exists("?w", c.fact("on", "?u", "?w") & c.fact("block", "?w")),
             reason="three blocks are taller than the closed box", id="two-high")
    c.forbid(c.action("stack", o="?o", u="?u"),
             when=c.fact("bigblock", "?o") & c.fact("bigblock", "?u"),
             reason="two big blocks are taller than the closed box", id="big-on-big")
    c.forbid(c.action("stack", o="?o", u="?u"),
             when=(c.fact("bigblock", "?o") | c.fact("bigblock", "?u"))
             & c.exists("?s", c.fact("on", "?u", "?s") & c.fact("slab", "?s")),
             reason="on a slab, a big block and another block are taller than the closed box",
             id="slab-small-only")
