"""Agent classes: one per family; the configs in conf/algo make the algorithms."""
