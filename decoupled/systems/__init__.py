"""Drake systems for one decoupled joint: reference, plant, friction,
controllers and metrics. Each module holds one concept."""
