"""Loop closures: candidates (``detector`` with map_closures, ``proximity``, ``revisits``),
their geometric check (``verify``) and the ``Closure``/``LocalMap`` records (``closure``)."""
