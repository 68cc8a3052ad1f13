# Spaced repetition: review when exp(-t/S) < threshold; each review multiplies S by growth.
name: forgetting_curve
initial_strength: 5.0
growth: 1.5
threshold: 0.5
