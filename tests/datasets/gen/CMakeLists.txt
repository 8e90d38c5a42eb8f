afb_add_test(NAME datagen_test SOURCES maze2d_recipe_test.cc LIBS afb_datagen)
afb_add_test(NAME antmaze_recipe_test SOURCES antmaze_recipe_test.cc LIBS afb_datagen)
