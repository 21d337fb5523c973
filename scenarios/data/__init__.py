"""Data files and motion-capture import: the npz demonstration file, ``--data`` sources, Motive CSV and C3D takes."""
