"""Semantic attachments: geometric predicates and relations evaluated on the scene."""
