"""The operator console: watch and steer a running graph from a browser (docs/console.md)."""
