"""Networks: temporal U-Net, DDPM; later the regressor and classifier."""
