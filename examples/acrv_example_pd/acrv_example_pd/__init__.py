"""A third party's attitude controller for the ACRV graph (docs/own_node.md)."""
