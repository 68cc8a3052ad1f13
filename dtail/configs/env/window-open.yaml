# Meta-World v3 window-open-v3, MT1-style (39 / Box(4), horizon 500); success: info["success"] ever 1
name: window-open
physics: null
