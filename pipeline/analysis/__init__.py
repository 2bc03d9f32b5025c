"""Studies built on the models and the LTI library (not part of any run): the
controllability study of the simplified 3D vehicle (thesis 5.3, Table 5.4 of docs)."""
