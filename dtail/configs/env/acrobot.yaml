# Acrobot-v1 (6 / Discrete(3), horizon 500); success: terminated (tip above the line)
name: acrobot
physics: null
