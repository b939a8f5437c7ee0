# The semantic dataset (Sec. VIII-C, Table VI): every object of the library x every placing area
# of the library (all 16 kinds the scenes use, 2 or 3 instances of each: 47 areas), graded by the
# preference table. (Until issue 21 it held 11 areas of 9 kinds; couches, cabinets, fridges,
# hooks, drawers, recycle bins and whiteboards were never seen in training.)
name: semantic
kind: semantic
seed: 0
pairs:
- objects: [plate, bowl, mug, martini_glass, cup, spoon, pen, candy_cane, disc, tuning_fork, book,
            bottle, box, hanger, shoe, toy, fruit, can]
  areas: [dish_rack_spikes_1, dish_rack_spikes_2, dish_rack_spikes_3, dish_rack_slots_1,
          dish_rack_slots_2, dish_rack_slots_3, dish_rack_wire_1, dish_rack_wire_2,
          dish_rack_wire_3, flat_surface_table_1, flat_surface_table_2, flat_surface_table_3,
          flat_surface_desk_1, flat_surface_desk_2, flat_surface_counter_1,
          flat_surface_counter_2, pen_holder_cup_1, pen_holder_cup_2, pen_holder_cup_3,
          stemware_holder_rails_1, stemware_holder_rails_2, stemware_holder_rails_3,
          hook_wall_board_1, hook_wall_board_2, hanging_rod_closet_1, hanging_rod_closet_2,
          bookshelf_levels_1, bookshelf_levels_2, bookshelf_levels_3, fridge_shelves_1,
          fridge_shelves_2, cabinet_shelves_1, cabinet_shelves_2, drawer_pulled_out_1,
          drawer_pulled_out_2, sink_basin_1, sink_basin_2, utensil_organizer_tray_1,
          utensil_organizer_tray_2, floor_ground_1, floor_ground_2, couch_three_seat_1,
          couch_three_seat_2, recycle_bin_round_1, recycle_bin_round_2, whiteboard_tray_1,
          whiteboard_tray_2]
