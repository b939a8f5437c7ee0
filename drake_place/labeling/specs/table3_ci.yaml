# A small stability dataset for the 1-trial CI version of `drake-place experiment table3`:
# enough pairs that the NENO models of plate@rack1, martini@stemware and bowl@flat each keep
# some training pairs once their object's category and their area are held out.
name: table3_ci
kind: stability
seed: 0
pairs:
- objects: [plate_1, disc_1]
  areas: [dish_rack_spikes_1, dish_rack_wire_1]
- objects: [martini_glass_1, mug_1]
  areas: [stemware_holder_rails_1, flat_surface_table_1]
placements_per_pair: 40
shard_size: 20
location_spacing_m: 0.03
