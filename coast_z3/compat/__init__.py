"""Compatibility layers for code written against other planning libraries."""
