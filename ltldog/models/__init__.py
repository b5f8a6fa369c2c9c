"""Networks: the temporal U-Net, the DDPM, the R-GCN value network (regressor and classifier)."""
