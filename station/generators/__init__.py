"""Model generators: the parametric object and area libraries, furniture, our robots, and Drake
models of the meshes users bring, written as SDFormat into `station/models/`. Read in this order:

- `sdf`, `geometry_parts`: SDFormat text and rigid parts from primitives.
- `object_models`, `area_models`, `furniture_models`, `robot_models`, `mesh_models`.
- `library`: the shipped asset library (objects, areas, their metadata and semantic grades).
"""
