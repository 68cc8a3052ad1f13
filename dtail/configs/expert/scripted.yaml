# Meta-World's shipped scripted policy for the env's task (metaworld.policies); no training.
algo: scripted
