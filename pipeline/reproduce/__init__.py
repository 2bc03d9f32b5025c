"""The thesis build: ``dde reproduce`` runs every shipped spec and sweep, draws every
figure and table and writes results/REPRODUCTION.md (docs/reproduction.md)."""
