"""File formats: the result file here; exporters and importers one module per format."""
