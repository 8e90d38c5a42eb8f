afb_add_test(NAME datagen_test SOURCES maze2d_recipe_test.cc LIBS afb_datagen)
