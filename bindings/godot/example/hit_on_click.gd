# Attach to the Demo root: a click hits the body along the view ray, at the point the
# ray meets it (add a collision shape to the body: a StaticBody3D with a
# ConcavePolygonShape3D of the mesh, say).
extends Node3D

@export var strength := 2.0  # N·s

func _unhandled_input(event: InputEvent) -> void:
    if event is InputEventMouseButton and event.pressed and event.button_index == MOUSE_BUTTON_LEFT:
        var camera := get_viewport().get_camera_3d()
        var from := camera.project_ray_origin(event.position)
        var direction := camera.project_ray_normal(event.position)
        var hit := get_world_3d().direct_space_state.intersect_ray(PhysicsRayQueryParameters3D.create(from, from + direction * 100.0))
        if hit:
            $Quaver.hit(hit.position, direction * strength)
