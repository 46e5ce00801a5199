"""Studies whose only product is evidence for the docs (each writes a generated file under docs/results/)."""
