"""The bottom layer: the types and readers every other part of vigia imports downward.

Nothing here imports from another vigia package but :mod:`vigia.errors`.
"""
