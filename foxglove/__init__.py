"""The Foxglove layout for a run's log (``mjchain-layout.json``), installed as the data package
``mjchain.foxglove`` (`mjchain.assets.foxglove_layout`; ``mjchain layout`` prints its path)."""
