"""The core: pure numpy, no Drake. The model, the law, the references, the configuration, the metrics and the typed results."""
