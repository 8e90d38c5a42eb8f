# datasets: HDF5 I/O, OfflineDataset, ActionFreeView, generation.
