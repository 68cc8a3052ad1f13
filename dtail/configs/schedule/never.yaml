# Never review: plain fine-tuning (the DTAIL-GAN + fine-tuning baseline).
name: never
