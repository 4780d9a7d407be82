"""Sub-commands of the ``toolmacgyver`` CLI; see :mod:`toolmacgyver.cli`."""
