"""The four stages of a request, one module each: ground (mention → food → nutrients), foods (nutrient gap →
foods), substitutes (food → similar foods) and recipes (foods → recipes under the relaxation cascade)."""
