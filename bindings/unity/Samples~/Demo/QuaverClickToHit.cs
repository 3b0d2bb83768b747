// The demo sample: click the body to hit it. A ray from the camera through the mouse finds
// the body's collider (add a MeshCollider or any collider covering it); the contact point
// and the ray's direction times Strength (N·s) go to QuaverDeformable.Hit, which plays the
// excitation that lands there along that direction.
using UnityEngine;

namespace Quaver.Samples
{
    [RequireComponent(typeof(QuaverDeformable))]
    public sealed class QuaverClickToHit : MonoBehaviour
    {
        [Tooltip("Impulse of a click, N·s.")]
        [SerializeField] float strength = 2f;

        QuaverDeformable body;
        Collider hitArea;

        void Awake()
        {
            body = GetComponent<QuaverDeformable>();
            hitArea = GetComponent<Collider>();
        }

        void Update()
        {
            if (!Input.GetMouseButtonDown(0) || Camera.main == null || hitArea == null) return;
            Ray ray = Camera.main.ScreenPointToRay(Input.mousePosition);
            RaycastHit contact;
            if (hitArea.Raycast(ray, out contact, 1000f)) body.Hit(contact.point, ray.direction * strength);
        }
    }
}
